//! acts-launch: starts every process of one session, shows progress, supervises them and
//! cleans up. Normally run through `scripts/launch.sh`.
//!
//! Supervision: children are polled every 10 ms (2 ms in realtime); if one exits before the
//! session is over (a crash, a SIGKILL, an error) the others get SIGTERM, then SIGKILL after a
//! grace period, and the launcher exits non-zero naming the process. Ctrl-C/SIGTERM to the
//! launcher stops the session the same way (the report is still written). A haptic,
//! generator or controller that dies (both clock modes) or stalls (realtime, [`StallWatch`])
//! is restarted instead (it rejoins; in lockstep the chain waits for it and hands it the
//! samples it missed as history; `processes.<name>.restart`, at most
//! `processes.<name>.max_restarts` times);
//! each restart is one line of `DIR/restarts.jsonl` (why and when), which the report lists
//! under `faults.restarts`. At the end every shared-memory entry of the session (prefix
//! `acts_<session>_` under /dev/shm and /tmp/iceoryx2) is removed.
//!
//! Split across machines (`--role station|vehicle`): each side starts its own processes plus
//! `acts-bridge`, which joins it to the other side over Zenoh (`--listen` / `--connect`). The
//! vehicle side has the monitor, its report and its progress; the station prints the link's
//! statistics (`DIR/network-station.json`) at the end.

use acts_outcome::restarts;
use acts_shm_types::{HEARTBEAT_LAST, topology};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Nice value of the monitor (not real-time).
const MONITOR_NICE: i32 = 10;

#[derive(Debug, Parser)]
#[command(
    name = "launch",
    version,
    about = "Run one acts session: haptic, generator, controller and plant processes plus the monitor"
)]
struct Args {
    /// Scenario configuration (TOML).
    #[arg(long, default_value = "config/hover.toml")]
    config: PathBuf,
    /// realtime: wall-clock pacing (hardware in the loop); lockstep: virtual time, deterministic.
    #[arg(long, default_value = "lockstep", value_parser = ["realtime", "lockstep"])]
    mode: String,
    /// Session length in seconds of simulated time (default: the config's duration_s).
    #[arg(long)]
    duration: Option<f64>,
    /// Output directory for the report and the logs (default: runs/<scenario>-<mode>-<time>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Directory of the process binaries (default: beside this executable).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Session id (default: derived from the pid and the time); isolates shared memory.
    #[arg(long)]
    session: Option<String>,
    /// No progress bar (logs only).
    #[arg(long)]
    quiet: bool,
    /// Re-run a recorded session: its config and its operator commands, tick by tick
    /// (lockstep reproduces it exactly). Overrides --config.
    #[arg(long, value_name = "RECORDING")]
    replay: Option<PathBuf>,
    /// Run one side of a session split across machines: station (the haptic process) or
    /// vehicle (generator, controller, plant, monitor); each with a bridge to the other.
    #[arg(long, value_enum, default_value_t = acts_kit::cli::Role::All)]
    role: acts_kit::cli::Role,
    /// Zenoh endpoint the bridge listens on (default for --role vehicle: tcp/127.0.0.1:7447).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint of the other side, e.g. tcp/HOST:7447.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// Name both sides share (their Zenoh keys are acts/<link>/...).
    #[arg(long, default_value = "acts")]
    link: String,
    /// Mutual TLS between the sides, with the certificates in DIR (scripts/make-certs.sh);
    /// endpoints are then quic/HOST:PORT (default for --role vehicle: quic/127.0.0.1:7447).
    #[arg(long, value_name = "DIR")]
    tls: Option<PathBuf>,
    /// Link delay each way (ms), overriding the config's [link]: injected by each side's
    /// bridge on what it receives, or emulated by the haptic process on one machine.
    #[arg(long, value_name = "MS")]
    delay_ms: Option<f64>,
    /// Link jitter, +- ms on each sample's delay (order kept), overriding [link].
    #[arg(long, value_name = "MS")]
    jitter_ms: Option<f64>,
    /// Probability in [0, 1) that a sample is lost each way, overriding [link].
    #[arg(long, value_name = "P")]
    loss: Option<f64>,
    /// Lockstep: CPUs the chain may claim, 1 or 2, overriding [realtime] lockstep_cpus. With 2
    /// (when free) the chain's hand-offs spin instead of sleeping; give 1 to run lockstep
    /// sessions side by side.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(1..=2))]
    lockstep_cpus: Option<u8>,
}

/// Default address of a vehicle's bridge: loopback only, unless told otherwise.
const DEFAULT_LISTEN: &str = "127.0.0.1:7447";

impl Args {
    fn side(&self) -> topology::Side {
        self.role.side()
    }

    /// The bridge's own flags (none on one machine).
    fn bridge_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        let mut listen = self.listen.clone();
        if listen.is_empty() && self.connect.is_empty() && self.side() == topology::Side::Vehicle {
            let scheme = if self.tls.is_some() { "quic" } else { "tcp" };
            listen.push(format!("{scheme}/{DEFAULT_LISTEN}"));
        }
        for l in &listen {
            v.extend(["--listen".into(), l.clone()]);
        }
        for c in &self.connect {
            v.extend(["--connect".into(), c.clone()]);
        }
        v.extend(["--link".into(), self.link.clone()]);
        if let Some(dir) = &self.tls {
            // Absolute: the bridge may run from another directory.
            let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.clone());
            v.extend(["--tls".into(), dir.display().to_string()]);
        }
        v
    }

    /// The config's [link] with the flags given over it; whether any was given.
    fn link_over(&self, cfg: &mut acts_config::Config) -> Result<bool, String> {
        let given = [self.delay_ms, self.jitter_ms, self.loss];
        let l = &mut cfg.link;
        l.delay_ms = self.delay_ms.unwrap_or(l.delay_ms);
        l.jitter_ms = self.jitter_ms.unwrap_or(l.jitter_ms);
        l.loss = self.loss.unwrap_or(l.loss);
        l.validate()
            .map_err(|e| format!("--delay-ms / --jitter-ms / --loss: {e}"))?;
        Ok(given.iter().any(Option::is_some))
    }
}

/// The session's config with the command line's link in it, beside the report (the recording
/// and the report then hold what was flown).
fn write_session_config(cfg: &acts_config::Config, out: &Path) -> Result<PathBuf, String> {
    let path = out.join("session.toml");
    let toml = toml::to_string(cfg).map_err(|e| format!("session config: {e}"))?;
    std::fs::write(&path, toml).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// The processes of this side, in start order: readers before publishers, the bridge last.
fn processes_of(side: topology::Side) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = topology::launch_order().filter(|n| side.runs(n)).collect();
    if side.runs(topology::BRIDGE) {
        v.push(topology::BRIDGE);
    }
    v
}

/// The config of a recording, set up to replay its operator commands.
fn replay_config(recording: &Path, out: &Path) -> Result<PathBuf, String> {
    let bytes =
        std::fs::read(recording).map_err(|e| format!("--replay {}: {e}", recording.display()))?;
    let text = acts_recording::head(&bytes)
        .config_text()
        .ok_or_else(|| format!("--replay {}: no config recorded in it", recording.display()))?;
    let mut cfg = acts_config::Config::parse(&text)
        .map_err(|e| format!("--replay {}: recorded config: {e}", recording.display()))?;
    let abs = std::fs::canonicalize(recording)
        .map_err(|e| format!("--replay {}: {e}", recording.display()))?;
    cfg.haptic.driver = acts_config::HapticDriver::Replay;
    cfg.haptic.replay_path = abs.display().to_string();
    // The recorded commands are those the generator got: the link is in them already.
    cfg.link = acts_config::Link::default();
    std::fs::create_dir_all(out).map_err(|e| format!("--out {}: {e}", out.display()))?;
    let path = out.join("replay.toml");
    let toml = toml::to_string(&cfg).map_err(|e| format!("replay config: {e}"))?;
    std::fs::write(&path, toml).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

struct Proc {
    name: &'static str,
    child: Child,
    done: Option<std::process::ExitStatus>,
}

fn describe(status: &std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    if let Some(sig) = status.signal() {
        let name = match sig {
            9 => "SIGKILL",
            15 => "SIGTERM",
            11 => "SIGSEGV",
            6 => "SIGABRT",
            2 => "SIGINT",
            _ => "signal",
        };
        format!("killed by {name} ({sig})")
    } else {
        format!("exit code {}", status.code().unwrap_or(-1))
    }
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill() on a pid we spawned and have not yet reaped; no memory is touched.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("launch: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// What every process of the session is started with.
struct Spawn<'a> {
    bin_dir: &'a Path,
    config: &'a Path,
    session: &'a str,
    mode: &'a str,
    duration: f64,
    start_unix: u64,
    out: &'a Path,
    logs: &'a Path,
    role: topology::Side,
    bridge: Vec<String>,
    cpu: Vec<usize>,
}

impl Spawn<'_> {
    /// Starts `acts-<name>`; `rejoin` after a crash (its log continues).
    fn start(&self, name: &str, rejoin: bool) -> Result<Child, String> {
        let log_path = self.logs.join(format!("{name}.log"));
        let log = std::fs::File::options()
            .create(true)
            .append(rejoin)
            .write(true)
            .truncate(!rejoin)
            .open(&log_path)
            .map_err(|e| format!("log file for {name}: {e}"))?;
        let mut cmd = Command::new(self.bin_dir.join(format!("acts-{name}")));
        cmd.arg("--config")
            .arg(self.config)
            .arg("--session")
            .arg(self.session)
            .arg("--mode")
            .arg(self.mode)
            .arg("--duration")
            .arg(self.duration.to_string())
            .env("ACTS_START_UNIX_S", self.start_unix.to_string())
            .stdin(Stdio::null())
            .stderr(log);
        cmd.arg("--role").arg(self.role.as_str());
        if !self.cpu.is_empty() {
            let cpus: Vec<String> = self.cpu.iter().map(|c| c.to_string()).collect();
            cmd.arg("--cpu").arg(cpus.join(","));
        }
        if name == "monitor" {
            cmd.arg("--out").arg(self.out).stdout(Stdio::piped());
        } else if name == topology::BRIDGE {
            cmd.arg("--out")
                .arg(self.out)
                .args(&self.bridge)
                .stdout(Stdio::null());
        } else {
            cmd.stdout(Stdio::null());
        }
        // Children ignore the terminal's Ctrl-C: the launcher stops them in order. The monitor
        // (recording, compression, reports) runs niced so that on a loaded machine it yields
        // the CPU to the real-time processes rather than competing with them.
        let niceness = if name == "monitor" { MONITOR_NICE } else { 0 };
        // A launcher that dies (even by SIGKILL) takes its children with it: the kernel sends
        // each SIGTERM, which their one shutdown path handles.
        let launcher_pid = std::process::id() as libc::pid_t;
        // SAFETY: setpgid, prctl(PR_SET_PDEATHSIG), getppid and setpriority in the child before
        // exec only change its own process group, parent-death signal and priority; no memory
        // is shared or allocated.
        unsafe {
            use std::os::unix::process::CommandExt;
            cmd.pre_exec(move || {
                libc::setpgid(0, 0);
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                // The launcher died between fork and prctl: nothing would signal us.
                if libc::getppid() != launcher_pid {
                    libc::_exit(1);
                }
                if niceness != 0 {
                    libc::setpriority(libc::PRIO_PROCESS, 0, niceness);
                }
                Ok(())
            });
        }
        if rejoin {
            cmd.arg("--rejoin");
        }
        cmd.spawn()
            .map_err(|e| format!("cannot start acts-{name}: {e}"))
    }
}

fn run(mut args: Args) -> Result<ExitCode, String> {
    if let Some(rec) = args.replay.clone() {
        let out = args
            .out
            .get_or_insert_with(|| PathBuf::from(format!("runs/replay-{}", std::process::id())))
            .clone();
        args.config = replay_config(&rec, &out)?;
    }
    let mut cfg = acts_config::Config::load(&args.config).map_err(|e| e.to_string())?;
    if args.replay.is_some()
        && [args.delay_ms, args.jitter_ms, args.loss]
            .iter()
            .any(Option::is_some)
    {
        return Err(
            "--replay: the recorded commands already went through the recorded link; drop \
             --delay-ms, --jitter-ms and --loss"
                .into(),
        );
    }
    let link_given = args.link_over(&mut cfg)?;
    let duration = match args.duration {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            return Err(format!(
                "--duration {d}: must be a positive number of seconds"
            ));
        }
        Some(d) => d,
        None => cfg.duration_s,
    };
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .map_err(|e| format!("cannot locate the binaries: {e}"))?
            .parent()
            .map(Path::to_path_buf)
            .ok_or("cannot locate the binaries")?,
    };
    let side = args.side();
    if side == topology::Side::Station && args.connect.is_empty() && args.listen.is_empty() {
        return Err(
            "--role station: give --connect ENDPOINT (the vehicle's bridge, e.g. \
                    tcp/HOST:7447) or --listen ENDPOINT"
                .into(),
        );
    }
    if side == topology::Side::All && !(args.listen.is_empty() && args.connect.is_empty()) {
        return Err("--listen and --connect join two sides: give --role station or vehicle".into());
    }
    if side == topology::Side::All && args.tls.is_some() {
        return Err(
            "--tls secures the link between two sides: give --role station or vehicle".into(),
        );
    }
    let procs_here = processes_of(side);
    for name in &procs_here {
        let b = bin_dir.join(format!("acts-{name}"));
        if !b.exists() {
            return Err(format!(
                "{} not found: build with `cargo build --release` or pass --bin-dir",
                b.display()
            ));
        }
    }
    let start_unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let session = args
        .session
        .clone()
        .unwrap_or_else(|| format!("s{}x{}", std::process::id(), start_unix % 100_000));
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/{}-{}-{}",
            cfg.scenario, args.mode, start_unix
        ))
    });
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs)
        .map_err(|e| format!("--out {}: cannot create: {e}", out.display()))?;
    let _ = std::fs::remove_file(out.join("report.json"));
    let _ = std::fs::remove_file(out.join(restarts::FILE));
    let restart_log = RestartLog(out.join(restarts::FILE));
    if link_given {
        args.config = write_session_config(&cfg, &out)?;
    }
    // Stale entries of an earlier session of this id go now, this session's on every way out.
    let entries = SessionEntries::claim(&session);
    // Machine-wide and for the whole session, both clock modes: every event wake-up of the
    // chain gets cheaper (lockstep's pace is four of them per tick).
    let _cpu_dma_latency = if cfg.realtime.cpu_dma_latency {
        match acts_kit::rt::hold_cpu_dma_latency() {
            Ok(f) => Some(f),
            Err(e) => {
                eprintln!("acts: {e}; running without it (event wake-ups cost more)");
                None
            }
        }
    } else {
        None
    };

    // Lockstep: CPUs of this session's chain, others for each lockstep session running beside
    // it (held until the launcher exits). Two spin the hand-offs; one CPU per session when
    // sessions run side by side.
    let cpu_claim = if args.mode == "lockstep" && cfg.realtime.lockstep_pin {
        let want = match args
            .lockstep_cpus
            .map_or(cfg.realtime.lockstep_cpus, u32::from)
        {
            // A recording monitor takes about half a CPU in lockstep: spinning hand-offs pay
            // only where it keeps a CPU of its own (docs/measurements.md). A split session's
            // chain crosses the bridge and does not spin.
            0 if side != topology::Side::All => 1,
            0 if cfg.monitor.record && acts_kit::rt::allowed_cpus().len() < 3 => 1,
            0 => 2,
            n => n as usize,
        };
        acts_kit::rt::claim_lockstep_cpus(want)
    } else {
        None
    };
    if let Some(c) = cpu_claim.as_ref().filter(|c| c.shared()) {
        eprintln!(
            "acts: every CPU runs another lockstep session; this one shares CPU {:?} (slower)",
            c.cpus
        );
    }

    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
    }
    let mut on = match side {
        topology::Side::All => String::new(),
        s => format!(", {} side", s.as_str()),
    };
    if !cfg.link.is_clean() {
        let l = &cfg.link;
        let how = if side == topology::Side::All {
            "emulated"
        } else {
            "injected"
        };
        on += &format!(
            ", link {} ms +- {} ms, loss {} ({how})",
            l.delay_ms, l.jitter_ms, l.loss
        );
    }
    eprintln!(
        "acts: session {session}{on}, scenario {} ({}), {} UAVs, mode {}, {duration} s -> {}",
        cfg.scenario,
        args.config.display(),
        cfg.uavs(),
        args.mode,
        out.display()
    );
    let has_monitor = side.runs(topology::MONITOR);

    // Realtime: the stall watch reads each process's heartbeat board.
    let realtime = args.mode == "realtime";
    let watch = if realtime {
        Some(StallWatch::open(&session, &cfg.processes)?)
    } else {
        None
    };
    // Every service exists before any process starts, made here one after another: the
    // processes only open them (no two race to create one), and they outlive any restart.
    let mode = if realtime {
        acts_kit::Mode::Realtime
    } else {
        acts_kit::Mode::Lockstep
    };
    let services = match acts_kit::Session::open(&session, "launch", mode)
        .and_then(|s| Ok((s.create_services()?, s)))
    {
        Ok(s) => s,
        Err(e) => return Err(format!("the session's services: {e}")),
    };
    let mut procs: Vec<Proc> = Vec::new();
    let progress = Arc::new(AtomicU64::new(0));
    let mut reader = None;
    let spawn = Spawn {
        bin_dir: &bin_dir,
        config: &args.config,
        session: &session,
        mode: &args.mode,
        duration,
        start_unix,
        out: &out,
        logs: &logs,
        role: args.side(),
        bridge: args.bridge_args(),
        cpu: cpu_claim
            .as_ref()
            .map(|c| c.cpus.clone())
            .unwrap_or_default(),
    };
    // A process that cannot be started stops the ones already running: they are stopped,
    // reaped and their session's entries removed, as at the end of a session.
    let spawned = (|| -> Result<(), String> {
        for name in procs_here {
            let mut child = spawn.start(name, false)?;
            let id = child.id();
            if name == "monitor"
                && let Some(stdout) = child.stdout.take()
            {
                let pr = progress.clone();
                reader = Some(std::thread::spawn(move || {
                    for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                        if let Some(rest) = line.strip_prefix("progress ")
                            && let Some(t) = rest.split_whitespace().next()
                            && let Ok(t) = t.parse::<f64>()
                        {
                            pr.store((t * 1000.0) as u64, Ordering::Relaxed);
                        }
                    }
                }));
            }
            procs.push(Proc {
                name,
                child,
                done: None,
            });
            if let Some(w) = &watch {
                w.started(name, id)?;
            }
        }
        Ok(())
    })();
    if let Err(e) = spawned {
        for p in &procs {
            signal(&p.child, libc::SIGTERM);
        }
        for p in procs.iter_mut() {
            let _ = p.child.wait();
        }
        return Err(format!("{e}; the processes already started were stopped"));
    }

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new((duration * 1000.0) as u64);
        b.set_style(
            ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {msg} simulated")
                .map_err(|e| e.to_string())?,
        );
        b
    };
    let started = Instant::now();
    let mut failure: Option<String> = None;
    let mut interrupted = false;
    let mut last_progress = (0u64, Instant::now());
    let mut restarts: BTreeMap<&str, u32> = BTreeMap::new();
    loop {
        for p in procs.iter_mut().filter(|p| p.done.is_none()) {
            if let Ok(Some(st)) = p.child.try_wait() {
                // A process whose policy allows it is started again and rejoins (in lockstep
                // the chain waits for it: the samples it missed reach it as history).
                let max = cfg.processes.max_restarts(p.name);
                let n = restarts.entry(p.name).or_default();
                // Killed by the stall watch: that is why it died.
                let stalled = watch.as_ref().and_then(|w| w.take_stall(p.name));
                let (cause, detail) = match stalled {
                    Some((ms, how)) => (
                        restarts::Cause::Stalled,
                        format!("no cycle for {ms} ms, {how}"),
                    ),
                    None => (restarts::Cause::Died, describe(&st)),
                };
                if !st.success() && !interrupted && failure.is_none() && *n < max {
                    *n += 1;
                    say(
                        &bar,
                        &format!(
                            "acts: process `{}` {} ({detail}); restarting it ({} of {max})",
                            p.name,
                            cause.as_str(),
                            *n
                        ),
                    );
                    // Session time: the monitor's last progress, plus in realtime the wall time
                    // since (it runs at the wall clock's pace; lockstep waits for the restart).
                    let since = if realtime {
                        last_progress.1.elapsed().as_secs_f64()
                    } else {
                        0.0
                    };
                    let at_s = (last_progress.0 > 0)
                        .then(|| (last_progress.0 as f64 / 1e3 + since).min(duration));
                    restart_log.append(&restarts::Restart {
                        process: p.name.to_string(),
                        cause,
                        detail: detail.clone(),
                        count: *n,
                        at_s,
                        at_ns: acts_kit::clock::now_ns(),
                    });
                    match spawn.start(p.name, true) {
                        Ok(c) => {
                            let id = c.id();
                            p.child = c;
                            if let Some(Err(e)) = watch.as_ref().map(|w| w.restarted(p.name, id)) {
                                failure = Some(e);
                            }
                            continue;
                        }
                        Err(e) => failure = Some(e),
                    }
                }
                p.done = Some(st);
                if !st.success() && failure.is_none() && !interrupted {
                    let log = logs.join(format!("{}.log", p.name));
                    // The process's own last word, if it gave one (a refused config, a start
                    // pose in an obstacle): the user should not have to open the log for it.
                    let said = last_error(&log, p.name)
                        .map(|e| format!(": {e}"))
                        .unwrap_or_default();
                    failure = Some(format!(
                        "process `{}` {} ({detail}){said}; see {}",
                        p.name,
                        cause.as_str(),
                        log.display()
                    ));
                }
            }
        }
        let ms = progress.load(Ordering::Relaxed);
        bar.set_position(ms.min((duration * 1000.0) as u64));
        bar.set_message(format!("{:.1}/{duration} s", ms as f64 / 1000.0));
        if ms != last_progress.0 {
            last_progress = (ms, Instant::now());
        }
        if procs.iter().all(|p| p.done.is_some()) {
            break;
        }
        if stop.load(Ordering::Relaxed) && !interrupted {
            interrupted = true;
            say(&bar, "acts: stopping the session (Ctrl-C)");
        }
        // A stalled session: nothing advanced for 60 s (a dead peer in lockstep, a hang).
        // A station has no monitor to tell progress: its link may wait for the vehicle.
        if has_monitor
            && failure.is_none()
            && !interrupted
            && last_progress.1.elapsed() > Duration::from_secs(60)
        {
            failure = Some("the session made no progress for 60 s".into());
        }
        if failure.is_some() || interrupted {
            break;
        }
        if let Some(w) = &watch {
            // Stalled processes are killed here; the death path above restarts them.
            for line in w.poll(&procs) {
                say(&bar, &line);
            }
        }
        // Realtime polls often enough for a 20 ms stall watch.
        std::thread::sleep(Duration::from_millis(if realtime { 2 } else { 10 }));
    }

    if failure.is_some() || interrupted {
        // Stop order: the control processes first, the monitor last so it can write its report.
        for p in procs
            .iter()
            .filter(|p| p.done.is_none() && p.name != "monitor")
        {
            signal(&p.child, libc::SIGTERM);
        }
        let grace = Instant::now();
        while grace.elapsed() < Duration::from_secs(3) {
            let mut alive = false;
            for p in procs.iter_mut().filter(|p| p.done.is_none()) {
                match p.child.try_wait() {
                    Ok(Some(st)) => p.done = Some(st),
                    _ => alive |= p.name != "monitor",
                }
            }
            if !alive {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for p in procs
            .iter()
            .filter(|p| p.done.is_none() && p.name == "monitor")
        {
            signal(&p.child, libc::SIGTERM);
        }
        let grace = Instant::now();
        while grace.elapsed() < Duration::from_secs(5)
            && procs
                .iter_mut()
                .any(|p| p.done.is_none() && !matches!(p.child.try_wait(), Ok(Some(_))))
        {
            std::thread::sleep(Duration::from_millis(10));
        }
        for p in procs.iter_mut() {
            if p.done.is_none() && !matches!(p.child.try_wait(), Ok(Some(_))) {
                signal(&p.child, libc::SIGKILL);
                p.done = p.child.wait().ok();
            }
        }
    }
    // Reap every child (PID 1 here does not reap orphans).
    for p in procs.iter_mut() {
        let _ = p.child.wait();
    }
    if let Some(r) = reader {
        let _ = r.join();
    }
    bar.finish_and_clear();
    drop(watch);
    drop(services);
    tracing_free_note(entries.remove());
    let wall = started.elapsed().as_secs_f64();

    let report = out.join("report.txt");
    if let Ok(text) = std::fs::read_to_string(&report) {
        println!("{text}");
    }
    let network = out.join(format!("network-{}.json", side.as_str()));
    if side != topology::Side::All
        && let Ok(text) = std::fs::read_to_string(&network)
    {
        println!("link ({} side): {}", side.as_str(), network_line(&text));
    }
    if let Some(f) = failure {
        eprintln!("acts: session failed: {f}");
        return Ok(ExitCode::FAILURE);
    }
    if interrupted {
        eprintln!(
            "acts: session interrupted after {wall:.1} s; partial report in {}",
            out.display()
        );
        return Ok(ExitCode::from(130));
    }
    if !has_monitor {
        eprintln!(
            "acts: station done in {wall:.1} s wall; link statistics: {}",
            network.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    if !out.join("report.json").exists() {
        eprintln!("acts: the monitor wrote no report; see {}", logs.display());
        return Ok(ExitCode::FAILURE);
    }
    // The simulated time the monitor judged: shorter than asked when the goal ended it.
    let simulated = std::fs::read_to_string(out.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["outcome"]["ticks_evaluated"].as_f64())
        .map_or(duration, |n| n * cfg.plant.dt);
    let early = if simulated + 1e-6 < duration && cfg.goal.end_after_s.is_some() {
        format!(", ended at {simulated:.1} s, after the goal")
    } else {
        String::new()
    };
    eprintln!(
        "acts: done in {wall:.1} s wall ({:.2} simulated s per wall s{early}); report: {}",
        simulated / wall,
        out.join("report.json").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The realtime stall watch: every control process writes a heartbeat after each cycle
/// (`acts_kit::ipc::HeartbeatWriter`); one that has written its first (a second ago:
/// [`STALL_GRACE`]), not its last, and ran no cycle for `processes.<name>.stall_ms` although it
/// had work (a process that paces it cycled since; for the timer loops, any other process) is
/// killed with SIGKILL, and its death is handled as any other (restart by policy, cause
/// `stalled`). A process waiting on a stalled one is not stalled, a runnable one (starved of a
/// CPU) gets [`STARVED_FACTOR`] times the limit, and a launcher that was itself kept from
/// running for half the limit judges nobody in that poll.
struct StallWatch {
    session: acts_kit::Session,
    procs: Vec<Watched>,
    /// The previous poll: a launcher that was itself kept from running judges nobody.
    last_poll: std::cell::Cell<Option<Instant>>,
}

struct Watched {
    name: &'static str,
    /// The heartbeat of the current child (one blackboard per pid).
    beat: std::cell::RefCell<Option<acts_kit::HeartbeatReader>>,
    /// 0: not watched.
    stall_ns: u64,
    /// The processes whose output starts its cycles (none: its own timer).
    paced_by: Vec<&'static str>,
    state: std::cell::Cell<WatchState>,
}

#[derive(Clone, Copy, Default)]
struct WatchState {
    /// The newest heartbeat of the current child, once it wrote its first.
    seen: Option<acts_shm_types::Heartbeat>,
    /// When it was restarted (to say when it runs again).
    restarted: Option<(u32, Instant)>,
    /// Killed by the watch after this many ms without a cycle, in this state.
    stalled_ms: Option<u64>,
    stalled_how: &'static str,
    /// When the current child's first heartbeat was seen.
    first_seen: Option<Instant>,
}

/// A stalled process that is not stopped (runnable: starved of a CPU or busy in a loop;
/// sleeping or blocked in the kernel) is killed only after this many times its `stall_ms`.
/// Healthy processes were seen sleeping 20-50 ms with work pending on the shared 2-core
/// machine (once per some minutes, cause not found), and killing one mid-manoeuvre costs more
/// than waiting: its readers hold after 10 ms either way.
const STARVED_FACTOR: u64 = 10;

/// The scheduler state of `pid` (`R` runnable, `S` sleeping, `D` blocked, `T` stopped, ...).
fn proc_state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `pid (comm) S ...`: comm may hold spaces and parentheses, the state follows the last ')'.
    stat[stat.rfind(')')? + 1..].trim_start().chars().next()
}

/// A process is judged from one second after its first heartbeat on: the first cycles of a
/// process (page faults, caches, the others still starting) are irregular on a loaded machine.
const STALL_GRACE: Duration = Duration::from_secs(1);

impl StallWatch {
    fn open(session: &str, processes: &acts_config::Processes) -> Result<Self, String> {
        let s = acts_kit::Session::open(session, "launch", acts_kit::Mode::Realtime)
            .map_err(|e| format!("stall watch: {e}"))?;
        let procs = topology::PROCESSES
            .iter()
            .map(|p| {
                let stall_ms = processes.timing(p.name).map_or(0.0, |t| t.stall_ms);
                let mut paced_by = Vec::new();
                if let topology::Pacing::OnInput(i) = p.realtime {
                    paced_by.push(p.inputs[i].publisher);
                }
                if let Some(f) = p.fallback {
                    paced_by.push(p.inputs[f].publisher);
                }
                Ok(Watched {
                    name: p.name,
                    beat: Default::default(),
                    stall_ns: (stall_ms * 1e6) as u64,
                    paced_by,
                    state: Default::default(),
                })
            })
            .collect::<Result<_, String>>()?;
        Ok(Self {
            session: s,
            procs,
            last_poll: Default::default(),
        })
    }

    fn get(&self, name: &str) -> Option<&Watched> {
        self.procs.iter().find(|w| w.name == name)
    }

    /// `name` was killed for a stall: how long it had not cycled and in which state (once).
    fn take_stall(&self, name: &str) -> Option<(u64, &'static str)> {
        let w = self.get(name)?;
        let mut st = w.state.get();
        let ms = st.stalled_ms.take();
        w.state.set(st);
        ms.map(|ms| (ms, st.stalled_how))
    }

    /// `name` was started as `pid`: its heartbeat board (watched once it writes its first).
    fn started(&self, name: &str, pid: u32) -> Result<(), String> {
        let Some(w) = self.get(name) else {
            return Ok(());
        };
        // The old board goes with the dead process's node.
        *w.beat.borrow_mut() = None;
        *w.beat.borrow_mut() = Some(
            self.session
                .heartbeat_reader(name, pid)
                .map_err(|e| format!("stall watch: {e}"))?,
        );
        Ok(())
    }

    /// `name` runs again as `pid`: watched once it writes its first heartbeat.
    fn restarted(&self, name: &str, pid: u32) -> Result<(), String> {
        if let Some(w) = self.get(name) {
            w.state.set(WatchState {
                restarted: Some((pid, Instant::now())),
                ..WatchState::default()
            });
        }
        self.started(name, pid)
    }

    /// Reads every heartbeat, kills the stalled processes; returns what to tell the user.
    fn poll(&self, procs: &[Proc]) -> Vec<String> {
        let mut lines = Vec::new();
        for w in &self.procs {
            let Some(p) = procs.iter().find(|p| p.name == w.name && p.done.is_none()) else {
                continue;
            };
            let pid = p.child.id();
            let Some(hb) = w.beat.borrow().as_ref().map(|b| b.read()) else {
                continue;
            };
            let mut st = w.state.get();
            if hb.pid == pid {
                if st.seen.is_none()
                    && let Some((rpid, at)) = st.restarted
                    && rpid == pid
                {
                    lines.push(format!(
                        "acts: process `{}` runs again ({} ms after its restart)",
                        w.name,
                        at.elapsed().as_millis()
                    ));
                }
                st.seen = Some(hb);
                st.first_seen.get_or_insert_with(Instant::now);
            }
            w.state.set(st);
        }
        let now = acts_kit::clock::now_ns();
        let gap = self
            .last_poll
            .replace(Some(Instant::now()))
            .map_or(Duration::ZERO, |t| t.elapsed());
        for w in &self.procs {
            let mut st = w.state.get();
            let Some(hb) = st.seen else { continue };
            if w.stall_ns == 0
                || st.stalled_ms.is_some()
                || hb.flags & HEARTBEAT_LAST != 0
                || st.first_seen.is_none_or(|t| t.elapsed() < STALL_GRACE)
                || gap.as_nanos() as u64 > w.stall_ns / 2
            {
                continue;
            }
            let Some(p) = procs.iter().find(|p| p.name == w.name && p.done.is_none()) else {
                continue;
            };
            let idle = now.saturating_sub(hb.last_cycle_ns);
            // It had work it did not do: a process that paces it (for a timer loop, any other
            // process: the machine ran) cycled after its last cycle.
            let after = |q: &Watched| {
                q.state
                    .get()
                    .seen
                    .is_some_and(|qh| qh.last_cycle_ns > hb.last_cycle_ns)
            };
            let owed = if w.paced_by.is_empty() {
                self.procs.iter().any(|q| q.name != w.name && after(q))
            } else {
                w.paced_by.iter().any(|q| self.get(q).is_some_and(after))
            };
            if idle <= w.stall_ns || !owed || hb.pid != p.child.id() {
                continue;
            }
            // Only a stopped process is hung for sure. Runnable is starved (on a loaded machine
            // a process can wait tens of ms for a CPU), sleeping or blocked may be a slow wake:
            // they get STARVED_FACTOR times the limit.
            let state = proc_state(p.child.id());
            let stopped = matches!(state, Some('T' | 't'));
            if !stopped && idle <= w.stall_ns.saturating_mul(STARVED_FACTOR) {
                continue;
            }
            // It may have cycled while we looked.
            let again = w.beat.borrow().as_ref().map(|b| b.read());
            if again.is_some_and(|b| b.last_cycle_ns != hb.last_cycle_ns) {
                continue;
            }
            let ms = idle / 1_000_000;
            let how = match state {
                Some('T' | 't') => "stopped",
                Some('S') => "sleeping",
                Some('D') => "blocked in the kernel",
                Some('R') => "running",
                _ => "gone",
            };
            lines.push(format!(
                "acts: process `{}` stalled for {ms} ms ({how}); killing it",
                w.name
            ));
            signal(&p.child, libc::SIGKILL);
            st.stalled_ms = Some(ms);
            st.stalled_how = how;
            w.state.set(st);
        }
        lines
    }
}

/// The last `acts-<name>: error: ...` line of a process's log (its exit message), if any.
fn last_error(log: &Path, name: &str) -> Option<String> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(log).ok()?;
    let len = f.metadata().ok()?.len();
    // The tail is enough: the message is the process's last line.
    f.seek(SeekFrom::Start(len.saturating_sub(16 * 1024)))
        .ok()?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail).ok()?;
    let prefix = format!("acts-{name}: error: ");
    String::from_utf8_lossy(&tail)
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix(&prefix).map(str::to_string))
}

/// One line of a bridge's `network-<role>.json`: frames, losses, round trip, silences.
fn network_line(text: &str) -> String {
    let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else {
        return "unreadable".into();
    };
    let n = |k: &str| v[k].as_u64().unwrap_or(0);
    let rtt = |k: &str| v["rtt_ms"][k].as_f64().unwrap_or(f64::NAN);
    let silences = v["silences_ms"].as_array().map_or(0, Vec::len);
    format!(
        "{} frames received, {} lost, {} reordered, {} lost by injection; round trip p50 {:.2} \
         / p99 {:.2} / max {:.2} ms; {silences} silence(s) over {} ms",
        n("received"),
        n("lost"),
        n("reordered"),
        n("injected_lost"),
        rtt("p50"),
        rtt("p99"),
        rtt("max"),
        v["silence_limit_ms"].as_f64().unwrap_or(0.0)
    )
}

/// A line on stderr above the progress bar (also when the bar is hidden: `--quiet`).
fn say(bar: &ProgressBar, line: &str) {
    bar.suspend(|| eprintln!("{line}"));
}

/// The session's restart log (`DIR/restarts.jsonl`, read back by the report): one line per
/// restart, written at once.
struct RestartLog(PathBuf);

impl RestartLog {
    fn append(&self, r: &restarts::Restart) {
        use std::io::Write;
        let line = r.to_line();
        // One write of the whole line, unbuffered: a crash right after loses nothing.
        let written = std::fs::File::options()
            .create(true)
            .append(true)
            .open(&self.0)
            .and_then(|mut f| f.write_all(line.as_bytes()));
        if let Err(e) = written {
            eprintln!("acts: cannot log the restart to {}: {e}", self.0.display());
        }
    }
}

/// The session's entries in `/dev/shm` and iceoryx2's directories, removed when this is
/// dropped: on every early return of [`run`] (declared before the stall watch and the
/// services, it drops after them), or by [`SessionEntries::remove`] at the end.
struct SessionEntries {
    session: String,
    removed: bool,
}

impl SessionEntries {
    /// Removes what an earlier session of this id left.
    fn claim(session: &str) -> Self {
        acts_kit::ipc::remove_session_entries(session);
        Self {
            session: session.to_string(),
            removed: false,
        }
    }

    /// Removes them now; how many there were.
    fn remove(mut self) -> usize {
        self.removed = true;
        acts_kit::ipc::remove_session_entries(&self.session)
    }
}

impl Drop for SessionEntries {
    fn drop(&mut self) {
        if !self.removed {
            acts_kit::ipc::remove_session_entries(&self.session);
        }
    }
}

fn tracing_free_note(removed: usize) {
    if removed > 0 && std::env::var("ACTS_LOG").is_ok_and(|v| v.contains("debug")) {
        eprintln!("acts: removed {removed} leftover shared-memory entries");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_error_of_a_log_is_found() {
        let dir = std::env::temp_dir().join(format!("acts-launch-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("plant.log");
        std::fs::write(
            &log,
            "INFO plant started\nacts-plant: error: first\nWARN something\n\
             acts-plant: error: the start pose puts UAV 3 0.000 m from obstacles[2] (sphere)\n",
        )
        .unwrap();
        assert_eq!(
            last_error(&log, "plant").as_deref(),
            Some("the start pose puts UAV 3 0.000 m from obstacles[2] (sphere)")
        );
        assert_eq!(last_error(&log, "haptic"), None);
        assert_eq!(last_error(&dir.join("missing.log"), "plant"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
