//! Command line shared by every process; the launcher passes the same flags to all of them.

use clap::{Parser, ValueEnum};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    /// Wall-clock pacing: the plant and the haptic loop run on absolute-deadline timers.
    Realtime,
    /// Virtual time: the plant steps only when the whole chain has answered its state.
    Lockstep,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Realtime => "realtime",
            Mode::Lockstep => "lockstep",
        }
    }
}

#[derive(Debug, Clone, Parser)]
#[command(
    version,
    about = "acts process (normally started by scripts/launch.sh)"
)]
pub struct Args {
    /// Scenario configuration (TOML).
    #[arg(long, default_value = "config/hover.toml")]
    pub config: PathBuf,
    /// Session id: isolates this session's shared memory from every other session.
    #[arg(long, default_value = "default")]
    pub session: String,
    /// Clock mode.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Session length in seconds of simulated time (overrides the config's duration_s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Output directory (monitor only).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Started again by the launcher after a crash: join the running session from its latest
    /// samples instead of the config's initial state.
    #[arg(long)]
    pub rejoin: bool,
    /// Which side of a session split across machines runs here (the readers on the other
    /// side count as one, the bridge).
    #[arg(long, value_enum, default_value_t = Role::All)]
    pub role: Role,
    /// Lockstep: the CPUs the chain runs on, one or two, comma-separated (the launcher claims
    /// them per session; none: the last CPU this process may use). With two the chain
    /// alternates between them and its hand-offs spin.
    #[arg(long, value_delimiter = ',', num_args = 1)]
    pub cpu: Vec<usize>,
}

/// `--role`: see [`acts_shm_types::topology::Side`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Role {
    All,
    Station,
    Vehicle,
}

impl Role {
    pub fn side(self) -> acts_shm_types::topology::Side {
        use acts_shm_types::topology::Side;
        match self {
            Role::All => Side::All,
            Role::Station => Side::Station,
            Role::Vehicle => Side::Vehicle,
        }
    }
}

impl Args {
    pub fn parse_for(process: &str) -> Self {
        let name: &'static str = Box::leak(format!("acts-{process}").into_boxed_str());
        let m = <Args as clap::CommandFactory>::command()
            .name(name)
            .get_matches();
        <Args as clap::FromArgMatches>::from_arg_matches(&m).unwrap_or_else(|e| e.exit())
    }

    /// Loads and validates the config named by `--config`, applying `--duration`.
    pub fn load_config(&self) -> Result<acts_config::Config, crate::KitError> {
        let mut cfg = acts_config::Config::load(&self.config)?;
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(crate::KitError::Duration(d));
            }
            cfg.duration_s = d;
            // The override meets the same bounds as the file's value.
            cfg.validate()?;
        }
        Ok(cfg)
    }
}
