//! The monitor's session loop: reads every service of the topology, measures the machine
//! floor, records the session, serves the live view and writes the report.

use crate::MonitorError;
use crate::recorder::{self, Recorder};
use acts_kit::clock::{PeriodicTimer, now_ns};
use acts_kit::stats::Hist;
use acts_kit::{Args, Input, InputPort, Process};
use acts_outcome::report::{self, ReportInput};
use acts_outcome::session::SessionTally;
use acts_recording as recording;
use acts_recording::codec::FloorSample;
use acts_shm_types::{Actuation, CycleStats, HapticCommand, PlantState, Reference, topology};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const BUFFER: usize = 1024;

fn write_atomic(path: &Path, text: &str) -> Result<(), MonitorError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .map_err(|e| MonitorError::io(format!("write {}", tmp.display()), e))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| MonitorError::io(format!("rename to {}", path.display()), e))
}

/// CPU model, cores and kernel of this machine, for the record.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    format!("{cpu}, {cores} cores, Linux {}", kernel.trim())
}

/// The report's `meta` and the recording's `acts.session` metadata (the same, as strings).
fn session_meta(p: &Process, t0_unix_ns: u64) -> (Value, BTreeMap<String, String>) {
    let cfg = &p.config;
    let meta = serde_json::json!({
        "session": p.args.session,
        "scenario": cfg.scenario,
        "config": p.args.config.display().to_string(),
        "config_hash": cfg.hash_hex(),
        "seed": cfg.seed,
        "git_revision": std::env::var("ACTS_GIT_REV").unwrap_or_default(),
        "host": std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default().trim(),
        "machine": machine(),
        "start_unix_s": std::env::var("ACTS_START_UNIX_S").ok().and_then(|s| s.parse::<u64>().ok()),
        "recording_start_unix_ns": t0_unix_ns,
        "driver": cfg.haptic.driver,
        "mode": p.args.mode.as_str(),
        "duration_s": cfg.duration_s,
        "dt_s": cfg.plant.dt,
        "live_port": cfg.monitor.live_port,
    });
    let mut m: BTreeMap<String, String> = meta
        .as_object()
        .into_iter()
        .flatten()
        .map(|(k, v)| {
            let s = match v {
                Value::String(s) => s.clone(),
                Value::Null => String::new(),
                other => other.to_string(),
            };
            (k.clone(), s)
        })
        .collect();
    m.insert("format".into(), recording::FORMAT.into());
    m.insert("meta_json".into(), meta.to_string());
    (meta, m)
}

/// The monitor's whole session: subscribe, record, tally, then write the report.
pub fn run(args: Args) -> Result<(), MonitorError> {
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from("runs/latest"));
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| MonitorError::io(format!("--out {}: cannot create", out_dir.display()), e))?;
    let p = Process::start("monitor", args, false)?;
    let cfg = &p.config;
    let s = &p.session;
    let state: Input<PlantState> = s.subscribe(topology::PLANT_STATE.name, BUFFER)?;
    let command: Input<HapticCommand> = s.subscribe(topology::HAPTIC_COMMAND.name, BUFFER)?;
    let reference: Input<Reference> = s.subscribe(topology::REFERENCE.name, BUFFER)?;
    let actuation: Input<Actuation> = s.subscribe(topology::ACTUATION.name, BUFFER)?;
    let stats: Vec<(&str, Input<CycleStats>)> = acts_shm_types::topology::process_names()
        .iter()
        .map(|n| {
            s.subscribe(&topology::stats_service(n), 64)
                .map(|i| (*n, i))
        })
        .collect::<Result<_, _>>()?;

    let t0_unix_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let (meta, meta_strings) = session_meta(&p, t0_unix_ns);
    let mon = &cfg.monitor;
    let recording_on = mon.record;
    let mut rec = if recording_on || mon.live_port.is_some() {
        let r = Recorder::start(
            recorder::Options {
                path: recording_on.then(|| out_dir.join(recording::FILE_NAME)),
                live_port: mon.live_port,
                scene_hz: mon.scene_hz,
                dt: cfg.plant.dt,
                t0_unix_ns,
            },
            cfg,
            &acts_shm_types::topology::process_names(),
            &meta_strings,
        )?;
        if let Some(port) = r.live_port() {
            tracing::info!("live view: ws://127.0.0.1:{port} (Foxglove: open connection)");
        }
        Some(r)
    } else {
        None
    };

    // The machine floor: a bare 1 kHz absolute-deadline timer with the timed loops' options,
    // on the machine-wide grid half a period from the haptic loop (no loop wakes there).
    // Its samples go to the recording through a channel (the thread never touches a file).
    let floor_stop = Arc::new(AtomicBool::new(false));
    let (floor_tx, floor_rx) = mpsc::channel::<FloorSample>();
    let floor = {
        let stop = floor_stop.clone();
        let rt = cfg.realtime.clone();
        let realtime = p.args.mode == acts_kit::Mode::Realtime;
        let send = rec.is_some();
        std::thread::Builder::new()
            .name("machine-floor".into())
            .spawn(move || {
                let _g = realtime.then(|| acts_kit::rt::apply(&rt, true));
                let mut h = Hist::new();
                let spin_ns = (rt.spin_us * 1e3) as u64;
                let mut t =
                    PeriodicTimer::aligned(1_000_000, acts_kit::rt::FLOOR_PHASE_NS, spin_ns);
                let mut seq = 0;
                while !stop.load(Ordering::Relaxed) {
                    let release = t.wait();
                    let lateness = now_ns().saturating_sub(release);
                    h.record_ns(lateness);
                    if send {
                        let _ = floor_tx.send(FloorSample {
                            seq,
                            release_ns: release,
                            lateness_ns: lateness,
                        });
                    }
                    seq += 1;
                }
                h
            })
            .map_err(|e| MonitorError::io("machine floor thread", e))?
    };

    let mut tally = SessionTally::new(cfg, p.args.mode == acts_kit::Mode::Realtime);
    let mut end_seen: Option<Instant> = None;
    let mut shutdown_at: Option<Instant> = None;
    let mut last_progress = Instant::now();
    let duration = cfg.duration_s;
    let mut stdout = std::io::stdout();
    let ended;
    loop {
        // Statistics first: a process sends its final ones after its last sample, so whatever
        // final is seen here, the data drained below holds everything sent before it.
        for (name, input) in &stats {
            input.drain(|st, h| {
                tally.on_stats(name, st);
                if let Some(r) = &mut rec {
                    r.stats(name, h, st);
                }
            })?;
        }
        state.drain(|st, h| {
            tally.on_state(h, st);
            if let Some(r) = &mut rec {
                r.state(h, st);
            }
            if h.is_end() && end_seen.is_none() {
                end_seen = Some(Instant::now());
            }
        })?;
        reference.drain(|r, h| {
            tally.on_reference(h, r);
            if let Some(rc) = &mut rec {
                rc.reference(h, r);
            }
        })?;
        command.drain(|c, h| {
            tally.on_command(h, c);
            if let Some(r) = &mut rec {
                r.command(h, c);
            }
        })?;
        actuation.drain(|a, h| {
            tally.on_actuation(h, a);
            if let Some(r) = &mut rec {
                r.actuation(h, a);
            }
        })?;
        if let Some(r) = &mut rec {
            for f in floor_rx.try_iter() {
                r.floor(&f);
            }
            r.flush_if_due();
        }
        if last_progress.elapsed() > Duration::from_millis(250) {
            last_progress = Instant::now();
            let _ = writeln!(stdout, "progress {:.3} {duration:.3}", tally.sim_time);
            let _ = stdout.flush();
        }
        let all_final = tally.finals.len() == acts_shm_types::topology::PROCESSES.len();
        if all_final {
            // Completed: the plant's last state (end flag) was seen; finals without it come
            // from processes that stopped on a shutdown (which may reach them before us).
            ended = if end_seen.is_some() {
                "completed"
            } else {
                "interrupted"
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
        match p.args.mode {
            // Every millisecond, not on every state: waking on each one is a system call and
            // a wake-up of another CPU on the plant's path, once a tick (the buffers hold
            // 1,024 samples, the chain ~20 a millisecond).
            acts_kit::Mode::Lockstep => std::thread::sleep(Duration::from_millis(1)),
            acts_kit::Mode::Realtime => {
                let _ = state.wait_notified(Duration::from_millis(1));
            }
        }
    }
    floor_stop.store(true, Ordering::Relaxed);
    let floor = floor.join().map_err(|_| MonitorError::FloorPanicked)?;
    let (finals, samples) = tally.finish();

    let recording = match rec.take() {
        Some(mut r) => {
            // Every floor sample the histogram holds is in the recording too.
            for f in floor_rx.try_iter() {
                r.floor(&f);
            }
            let end = BTreeMap::from([("ended".to_string(), ended.to_string())]);
            r.finish(end)
        }
        None => serde_json::json!({ "enabled": false }),
    };
    let outcome = &tally.outcome;
    let input = ReportInput {
        cfg,
        scenario: &cfg.scenario,
        mode: p.args.mode.as_str(),
        duration_s: outcome.last_time_s - outcome.first_time_s.unwrap_or(0.0),
        uavs: cfg.uavs(),
        stats: &finals,
        machine_floor: floor.percentiles_us(),
        outcome,
        infeasible_tensions: tally.infeasible,
        samples_seen: &samples,
        meta,
        ended,
        recording,
        faults: tally
            .faults
            .json(&acts_outcome::restarts::Restarts::read(&out_dir)),
        tick_wall_us: tally.tick_wall_us(),
        network: report::network(&out_dir),
    };
    let json = report::to_json(&input);
    let text = report::to_text(&json);
    write_atomic(
        &out_dir.join("report.json"),
        &serde_json::to_string_pretty(&json)?,
    )?;
    write_atomic(&out_dir.join("report.txt"), &text)?;
    tracing::info!("report written to {}", out_dir.display());
    Ok(())
}
