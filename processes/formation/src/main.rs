//! `acts-formation`: check a config's formation, or make a well-conditioned one.

use acts_config::Config;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "Check a formation, or make a well-conditioned one for m cables"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the formation's wrench-matrix condition number, closest UAVs and cables, the
    /// largest force and torque held along each axis, and the feasible elevation range.
    Check {
        /// The session config (its [system] and [limits]).
        config: PathBuf,
    },
    /// Print a [system.formation] block for M cables (6..=16).
    Make {
        /// Number of cables.
        #[arg(long)]
        cables: usize,
        /// Cable length (m).
        #[arg(long, default_value_t = 2.0)]
        length: f64,
        /// Nominal elevation (deg); cables alternate 2 deg below and above it.
        #[arg(long, default_value_t = 40.0)]
        elevation: f64,
        /// Take the payload's size from this config (default: the default payload).
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { config } => Config::load(&config)
            .map_err(|e| e.to_string())
            .and_then(|cfg| acts_formation::check(&cfg).map_err(|e| e.to_string()))
            .map(|c| print!("{}", c.render())),
        Command::Make {
            cables,
            length,
            elevation,
            config,
        } => config
            .map(|p| Config::load(&p))
            .transpose()
            .map_err(|e| e.to_string())
            .and_then(|cfg| {
                let cfg = cfg.unwrap_or_default();
                acts_formation::make(&cfg, cables, length, elevation).map_err(|e| e.to_string())
            })
            .map(|(made, c)| {
                // The check as comments above the block, so a pasted block says what it gives.
                println!("# acts-formation make --cables {cables} --length {length} --elevation {elevation}");
                for line in c.render().lines() {
                    println!("# {line}");
                }
                print!("{}", made.to_toml());
            }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("acts-formation: error: {e}");
            ExitCode::FAILURE
        }
    }
}
