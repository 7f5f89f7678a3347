//! acts-report RECORDING [--out DIR] [--csv]: report.json, report.txt and figures/*.png of a
//! session, from its recording alone (DIR defaults to the recording's directory); with --csv
//! its time series in series/*.csv too.

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "Regenerate an acts session's report and figures from its recording"
)]
struct Args {
    /// The session recording (DIR/session.mcap).
    recording: PathBuf,
    /// Output directory (default: the recording's directory).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the time series (plant states, references, operator commands, actuations)
    /// as CSV to OUT/series/.
    #[arg(long)]
    csv: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let out = args.out.unwrap_or_else(|| {
        args.recording
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_else(|| PathBuf::from("."))
    });
    match acts_report::run_with(&args.recording, &out, args.csv) {
        Ok(w) => {
            if !w.complete {
                eprintln!(
                    "acts-report: {} was cut short{}; the report covers what it holds",
                    args.recording.display(),
                    w.error.map(|e| format!(" ({e})")).unwrap_or_default()
                );
            }
            println!("{}", w.report_txt.display());
            println!("{}", w.report_json.display());
            for f in w.figures.iter().chain(&w.series) {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("acts-report: {e}");
            ExitCode::FAILURE
        }
    }
}
