//! The process kit: what every acts process shares, so that none re-implements it.
//!
//! - [`cli`]: the common command line (`--config`, `--session`, `--mode`, `--duration`).
//! - [`ipc`]: iceoryx2 node and typed ports under a per-session prefix, the ready barrier.
//! - [`clock`]: CLOCK_MONOTONIC stamps and the absolute-deadline 1 kHz timer.
//! - [`rt`]: real-time options (SCHED_FIFO, mlockall, affinity, timer slack, cpu_dma_latency).
//! - [`stats`]: per-cycle lateness, compute time, input age and deadline misses in HDR histograms.
//! - [`cycle`]: the cycle loop in both clock modes (realtime and lockstep).
//! - [`task`]: the [`Task`] trait and [`run_task`], the one runner of every control process.
//! - [`shutdown`]: one shutdown path for Ctrl-C and SIGTERM.
//! - [`impair`]: injected delay, jitter and loss on the station-vehicle link (`[link]`).
//!
//! A control process is a [`Task`] (its `main` is one call to [`run_task`]); the runner opens
//! its ports from the topology (`acts_shm_types::topology`), passes the ready barrier and runs
//! `wait -> step or hold -> publish -> finish` cycles. Statistics, logging and I/O stay here.

pub mod alloc_count;
pub mod cli;
pub mod clock;
pub mod cycle;
mod error;
pub mod impair;
pub mod ipc;
pub mod rt;
pub mod shutdown;
pub mod stats;
pub mod task;
pub mod ticks;
pub mod wake;

pub use cli::{Args, Mode};
pub use cycle::{Cycle, CycleLoop, Pacing, Wake};
pub use error::KitError;
pub use ipc::{HeartbeatReader, HeartbeatWriter, Input, InputPort, Output, Session};
pub use task::{Task, run_task};

use std::process::ExitCode;

/// Starts logging: `ACTS_LOG` (or `RUST_LOG`) holds an env filter, `info` by default.
pub fn init_logging(process: &str) {
    use tracing_subscriber::EnvFilter;
    let filter = std::env::var("ACTS_LOG")
        .or_else(|_| std::env::var("RUST_LOG"))
        .unwrap_or_else(|_| "info".to_string());
    // Colours only on a terminal: the launcher sends each process's stderr to logs/<process>.log.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::new(filter))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
    tracing::debug!(process, "logging started");
}

/// Runs a process body and turns its error into a message and a non-zero exit code.
pub fn main_with<E: std::fmt::Display>(
    process: &str,
    body: impl FnOnce(Args) -> Result<(), E>,
) -> ExitCode {
    init_logging(process);
    let args = Args::parse_for(process);
    let session = args.session.clone();
    let parent = std::os::unix::process::parent_id();
    let code = match body(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{process}: {e}");
            eprintln!("acts-{process}: error: {e}");
            ExitCode::FAILURE
        }
    };
    // Everything of the body, its node included, is dropped by now.
    if std::os::unix::process::parent_id() != parent {
        ipc::sweep_orphaned_session(&session);
    }
    code
}

/// Everything a process has after start-up: arguments, validated config, its iceoryx2 node,
/// the shutdown flag and the real-time options in force.
pub struct Process {
    pub name: String,
    pub args: Args,
    pub config: acts_config::Config,
    pub session: Session,
    pub shutdown: shutdown::Shutdown,
    pub rt: rt::RtGuard,
}

impl Process {
    /// `timed`: this process runs its own timer in realtime mode (haptic, plant).
    pub fn start(name: &str, args: Args, timed: bool) -> Result<Self, KitError> {
        let shutdown = shutdown::Shutdown::install()?;
        let config = args.load_config()?;
        let session = Session::open(&args.session, name, args.mode)?;
        let mut rt = match args.mode {
            Mode::Realtime => rt::apply(&config.realtime, timed),
            // The chain's processes run on the launcher's claim (one CPU, or two they
            // alternate between), the monitor off it where a CPU is left.
            Mode::Lockstep if config.realtime.lockstep_pin => {
                let who = acts_shm_types::topology::PROCESSES
                    .iter()
                    .position(|s| s.name == name)
                    .map_or(rt::LockstepPin::Monitor, rt::LockstepPin::Chain);
                rt::pin_for_lockstep(who, &args.cpu)
            }
            Mode::Lockstep => rt::RtGuard::default(),
        };
        // Across two CPUs, on one machine, a chain process spins its hand-offs; on one CPU a
        // spinner would hold the CPU its predecessor needs.
        if rt.chain_cpus == 2
            && args.role == cli::Role::All
            && acts_shm_types::topology::after_next_trigger(name).is_some()
        {
            rt.flags |= acts_shm_types::RT_SPIN_HAND_OFF;
        }
        tracing::info!(
            session = %args.session,
            mode = args.mode.as_str(),
            scenario = %config.scenario,
            "{name} started"
        );
        Ok(Self {
            name: name.to_string(),
            args,
            config,
            session,
            shutdown,
            rt,
        })
    }

    /// With `RT_SPIN_HAND_OFF` in force (lockstep, the chain across two CPUs): the service
    /// this process announces after each cycle, the trigger of the process after next, which
    /// shares its CPU.
    pub fn spin_hand_off(&self) -> Option<&'static acts_shm_types::topology::ServiceSpec> {
        (self.rt.flags & acts_shm_types::RT_SPIN_HAND_OFF != 0)
            .then(|| acts_shm_types::topology::after_next_trigger(&self.name))
            .flatten()
    }

    pub fn timing(&self) -> &acts_config::Timing {
        let p = &self.config.processes;
        match self.name.as_str() {
            "haptic" => &p.haptic,
            "generator" => &p.generator,
            "controller" => &p.controller,
            _ => &p.plant,
        }
    }

    /// This process's statistics output (read by the monitor).
    pub fn stats_output(&self) -> Result<Output<acts_shm_types::CycleStats>, KitError> {
        self.session
            .publish(&acts_shm_types::topology::stats_service(&self.name), 1)
    }

    /// This process's heartbeat (read by the launcher's stall watch).
    pub fn heartbeat_output(&self) -> Result<ipc::HeartbeatWriter, KitError> {
        self.session.heartbeat_writer(&self.name)
    }

    /// Ticks of the session: one plant state per plant step.
    pub fn session_ticks(&self) -> u64 {
        (self.config.duration_s / self.config.plant.dt).round() as u64
    }

    pub fn cycle_loop<'a>(
        &self,
        pacing: Pacing<'a>,
        inputs: Vec<&'a dyn InputPort>,
        stats_out: Output<acts_shm_types::CycleStats>,
    ) -> CycleLoop<'a> {
        let t = self.timing();
        let mut rec = stats::CycleRecorder::new(&self.name, t.period_us, t.deadline_us);
        rec.rt_flags = self.rt.flags;
        CycleLoop::new(
            pacing,
            inputs,
            rec,
            stats_out,
            self.shutdown.clone(),
            std::time::Duration::from_secs_f64(self.config.monitor.stats_interval_ms / 1e3),
        )
    }

    /// This process's own absolute-deadline timer (realtime).
    pub fn timer_pacing<'a>(&self) -> Pacing<'a> {
        Pacing::Timer {
            period_ns: (self.timing().period_us * 1e3) as u64,
            phase_ns: (self.config.processes.phase_us(&self.name) * 1e3) as u64,
            spin_ns: (self.config.realtime.spin_us * 1e3) as u64,
        }
    }

    pub fn barrier(
        &self,
        outputs: &[&dyn ipc::OutputPort],
        inputs: &[&dyn InputPort],
    ) -> Result<(), KitError> {
        ipc::ready_barrier(
            outputs,
            inputs,
            std::time::Duration::from_secs(20),
            &self.shutdown,
        )
    }
}
