//! acts-evaluate: the table of scripts/evaluate.sh from the scenarios' report.json files.
//! Exits 1 if any scenario misses a mark or has no readable report.
use acts_report::evaluate::{Row, table};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Print one table row per scenario (session directory or report.json) and the missed marks.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Session directories (holding report.json) or report.json files.
    #[arg(required = true)]
    reports: Vec<PathBuf>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let rows: Vec<Row> = args.reports.iter().map(|p| Row::from_path(p)).collect();
    print!("{}", table(&rows));
    if rows.iter().all(Row::passed) {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
