//! acts-faults: the table of scripts/faults.sh from the campaign's session directories.
//! Exits 1 if any fault misses a mark.
use acts_report::faults::{Row, table};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Print one row per injected fault (a session directory with case.txt, exit and report.json)
/// and every missed mark.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[arg(required = true)]
    sessions: Vec<PathBuf>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let rows: Vec<Row> = args.sessions.iter().map(|d| Row::from_dir(d)).collect();
    print!("{}", table(&rows));
    if rows.iter().all(|r| r.missed().is_empty()) {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
