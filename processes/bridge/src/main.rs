//! acts-bridge: joins a station and a vehicle over Zenoh (see `acts_bridge::run`).

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    acts_kit::init_logging("bridge");
    let args = acts_bridge::run::BridgeArgs::parse();
    match acts_bridge::run::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("bridge: {e}");
            eprintln!("acts-bridge: error: {e}");
            ExitCode::FAILURE
        }
    }
}
