//! acts-monitor: reads every service, measures the machine floor, writes the report.

use acts_kit::clock::{PeriodicTimer, now_ns};
use acts_kit::stats::Hist;
use acts_kit::{Args, Input, InputPort, Process};
use acts_monitor::outcome::Outcome;
use acts_monitor::report::{self, ReportInput};
use acts_shm_types::{
    Actuation, CycleStats, HapticCommand, Header, PlantState, Reference, service,
};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const BUFFER: usize = 1024;

fn main() -> ExitCode {
    acts_kit::main_with("monitor", run)
}

/// Counts samples and the ones lost in transit (gaps in the publisher's sequence).
#[derive(Default)]
struct SeqTrack {
    seen: u64,
    lost: u64,
    last: Option<u64>,
}

impl SeqTrack {
    fn see(&mut self, h: &Header) {
        self.seen += 1;
        if let Some(l) = self.last
            && h.seq > l + 1
        {
            self.lost += h.seq - l - 1;
        }
        self.last = Some(h.seq);
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("rename to {}: {e}", path.display()))
}

fn run(args: Args) -> Result<(), String> {
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from("runs/latest"));
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| format!("--out {}: cannot create: {e}", out_dir.display()))?;
    let p = Process::start("monitor", args, false)?;
    let cfg = &p.config;
    let s = &p.session;
    let state: Input<PlantState> = s.subscribe(service::PLANT_STATE, BUFFER)?;
    let command: Input<HapticCommand> = s.subscribe(service::HAPTIC_COMMAND, BUFFER)?;
    let reference: Input<Reference> = s.subscribe(service::REFERENCE, BUFFER)?;
    let actuation: Input<Actuation> = s.subscribe(service::ACTUATION, BUFFER)?;
    let stats: Vec<(&str, Input<CycleStats>)> = acts_kit::topology::PROCESSES
        .iter()
        .map(|n| {
            s.subscribe(&format!("{}{n}", service::STATS_PREFIX), 64)
                .map(|i| (*n, i))
        })
        .collect::<Result<_, _>>()?;

    // The machine floor: a bare 1 kHz absolute-deadline timer with the timed loops' options.
    let floor_stop = Arc::new(AtomicBool::new(false));
    let floor = {
        let stop = floor_stop.clone();
        let rt = cfg.realtime.clone();
        let realtime = p.args.mode == acts_kit::Mode::Realtime;
        std::thread::Builder::new()
            .name("machine-floor".into())
            .spawn(move || {
                let _g = realtime.then(|| acts_kit::rt::apply(&rt, true));
                let mut h = Hist::new();
                let mut t = PeriodicTimer::new(1_000_000, (rt.spin_us * 1e3) as u64);
                while !stop.load(Ordering::Relaxed) {
                    let release = t.wait();
                    h.record_ns(now_ns().saturating_sub(release));
                }
                h
            })
            .map_err(|e| format!("machine floor thread: {e}"))?
    };

    let mut outcome = Outcome::new(cfg);
    let mut finals: BTreeMap<String, CycleStats> = BTreeMap::new();
    let mut latest: BTreeMap<String, CycleStats> = BTreeMap::new();
    let mut tracks: BTreeMap<&str, SeqTrack> = BTreeMap::new();
    let mut infeasible = 0u64;
    let mut end_seen: Option<Instant> = None;
    let mut shutdown_at: Option<Instant> = None;
    let mut last_progress = Instant::now();
    let duration = cfg.duration_s;
    let mut sim_time = 0.0;
    let mut stdout = std::io::stdout();
    let ended;
    loop {
        state
            .drain(|st, h| {
                tracks.entry("plant_state").or_default().see(h);
                outcome.on_state(h.tick, st);
                sim_time = st.time_s;
                if h.is_end() && end_seen.is_none() {
                    end_seen = Some(Instant::now());
                }
            })
            .map_err(|e| format!("monitor: {e}"))?;
        reference.drain(|r, h| {
            tracks.entry("reference").or_default().see(h);
            outcome.on_reference(h.tick, r);
        })?;
        command.drain(|c, h| {
            tracks.entry("haptic_command").or_default().see(h);
            outcome.on_feedback(&c.feedback_force);
        })?;
        actuation.drain(|a, h| {
            tracks.entry("actuation").or_default().see(h);
            infeasible = infeasible.max(a.infeasible_count);
        })?;
        for (name, input) in &stats {
            input.drain(|st, _| {
                latest.insert(name.to_string(), *st);
                if st.final_ != 0 {
                    finals.insert(name.to_string(), *st);
                }
            })?;
        }
        if last_progress.elapsed() > Duration::from_millis(250) {
            last_progress = Instant::now();
            let _ = writeln!(stdout, "progress {sim_time:.3} {duration:.3}");
            let _ = stdout.flush();
        }
        let all_final = finals.len() == acts_kit::topology::PROCESSES.len();
        if all_final {
            ended = if shutdown_at.is_some() {
                "interrupted"
            } else {
                "completed"
            };
            break;
        }
        if p.shutdown.requested() && shutdown_at.is_none() {
            shutdown_at = Some(Instant::now());
        }
        if let Some(t) = shutdown_at
            && t.elapsed() > Duration::from_secs(2)
        {
            ended = "interrupted";
            break;
        }
        if let Some(t) = end_seen
            && t.elapsed() > Duration::from_secs(10)
        {
            tracing::warn!("session ended but not every process sent its final statistics");
            ended = "incomplete";
            break;
        }
        let _ = state.wait_notified(Duration::from_millis(1));
    }
    floor_stop.store(true, Ordering::Relaxed);
    let floor = floor.join().map_err(|_| "machine floor thread panicked")?;
    outcome.finish();

    // Processes that never sent a final snapshot keep their last periodic one.
    for (k, v) in latest {
        finals.entry(k).or_insert(v);
    }
    let samples: BTreeMap<String, u64> = tracks
        .iter()
        .flat_map(|(k, t)| [(k.to_string(), t.seen), (format!("{k}_lost"), t.lost)])
        .collect();
    let meta = serde_json::json!({
        "session": p.args.session,
        "config": p.args.config.display().to_string(),
        "config_hash": cfg.hash_hex(),
        "seed": cfg.seed,
        "git_revision": std::env::var("ACTS_GIT_REV").unwrap_or_default(),
        "host": std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default().trim(),
        "start_unix_s": std::env::var("ACTS_START_UNIX_S").ok().and_then(|s| s.parse::<u64>().ok()),
        "driver": cfg.haptic.driver,
        "mode": p.args.mode.as_str(),
    });
    let input = ReportInput {
        scenario: &cfg.scenario,
        mode: p.args.mode.as_str(),
        duration_s: outcome.last_time_s - outcome.first_time_s.unwrap_or(0.0),
        uavs: cfg.uavs(),
        stats: &finals,
        machine_floor: floor.percentiles_us(),
        outcome: &outcome,
        infeasible_tensions: infeasible,
        samples_seen: &samples,
        meta,
        ended,
    };
    let json = report::to_json(&input);
    let text = report::to_text(&json);
    write_atomic(
        &out_dir.join("report.json"),
        &serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )?;
    write_atomic(&out_dir.join("report.txt"), &text)?;
    tracing::info!("report written to {}", out_dir.display());
    Ok(())
}
