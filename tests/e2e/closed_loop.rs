//! End-to-end: the closed loop through all processes (issue "the closed loop flies").
//! Lockstep sessions with short durations; numbers from the paper (section 5) and physics.

use acts_tests::*;
use std::time::{Duration, Instant};

fn hover() -> std::path::PathBuf {
    repo().join("config/hover.toml")
}

fn assert_tensions_in_bounds(r: &serde_json::Value) {
    let tmin = num(r, "outcome.tension_min_n");
    let tmax = num(r, "outcome.tension_max_n");
    assert!(
        tmin >= 0.1 && tmax <= 10.0,
        "tensions [{tmin}, {tmax}] N outside [0.1, 10]"
    );
}

#[test]
fn hover_lockstep_holds_the_pose_and_is_deterministic() {
    let _g = lockstep();
    let secs = 4.0;
    let a = session(&hover(), "lockstep", Some(secs), &out_dir("hover_a"));
    assert_eq!(a["ended"], "completed");
    assert_eq!(a["uavs"], 8);
    let rms = num(&a, "outcome.payload_rms_tracking_error_m");
    assert!(rms < 0.01, "payload RMS error {rms} m (mark: 1 cm)");
    let rot = num(&a, "outcome.max_orientation_error_deg");
    assert!(rot < 0.3, "orientation error {rot} deg (mark: 0.3 deg)");
    assert_tensions_in_bounds(&a);
    assert_eq!(num(&a, "outcome.collisions"), 0.0);
    let ticks = (secs * 1000.0) as u64;
    for p in ["haptic", "generator", "controller", "plant"] {
        assert_eq!(
            a["processes"][p]["cycles"].as_u64(),
            Some(ticks),
            "{p} cycles: {}",
            a["processes"][p]
        );
    }
    // The pace: one tick runs the four processes one after the other, so it takes at least
    // about their summed CPU time (p50s, so not exactly), and it is reported.
    let pace = &a["lockstep_pace"];
    let (wall, cpu) = (
        num(pace, "tick_wall_us"),
        num(pace, "compute_cpu_sum_p50_us"),
    );
    assert!(wall > 0.0 && cpu > 0.0, "{pace}");
    assert!(
        wall >= 0.8 * cpu,
        "a tick of {wall} us against {cpu} us of sequential CPU time"
    );
    // Same seed, same outcome: lockstep is deterministic to the last bit.
    let b = session(&hover(), "lockstep", Some(secs), &out_dir("hover_b"));
    assert_eq!(a["outcome"], b["outcome"]);
}

#[test]
fn the_chain_spinning_on_two_cpus_flies_the_same_hover_as_on_one() {
    // Alone on the machine: the two-CPU layout needs both CPUs free.
    let _g = serial();
    let cpus = acts_kit::rt::allowed_cpus().len();
    // Without a recording the launcher gives the chain two CPUs where there are two.
    let cfg = config_variant("hover.toml", "hover_unrecorded", |c| {
        c.monitor.record = false
    });
    let secs = Some(3.0);
    let spun = session(&cfg, "lockstep", secs, &out_dir("hover_spun"));
    let slept = session_with(
        &cfg,
        "lockstep",
        secs,
        &out_dir("hover_slept"),
        &["--lockstep-cpus", "1"],
    );
    let spins = |r: &serde_json::Value, p: &str| {
        r["processes"][p]["rt_options"]
            .as_array()
            .is_some_and(|o| o.iter().any(|x| x == "spin_hand_off"))
    };
    for p in ["haptic", "generator", "controller", "plant"] {
        assert_eq!(spins(&spun, p), cpus >= 2, "{p}: {}", spun["processes"][p]);
        assert!(!spins(&slept, p), "{p} spun on one CPU");
        assert_eq!(spun["processes"][p]["cycles"].as_u64(), Some(3000), "{p}");
    }
    // How the chain hands off changes nothing of what it computes.
    assert_eq!(spun["outcome"], slept["outcome"]);
    assert_eq!(spun["outcome"]["verdict"], "pass", "{}", spun["outcome"]);
}

#[test]
fn disturbances_are_rejected_and_the_payload_recovers() {
    let _g = lockstep();
    // The paper's D1-D4 with shorter phases (3 s instead of 10 s); gaps stay 5 s.
    let cfg = config_variant("disturbances.toml", "disturbances_short", |c| {
        c.disturbances.start_s = 1.0;
        c.disturbances.phase_s = 3.0;
        c.duration_s = c.disturbances.end_s() + c.monitor.settle_time_s + 0.5;
    });
    let r = session(&cfg, "lockstep", None, &out_dir("disturbances"));
    // Every cable stays taut and under its limit through all four phases, D2's onset included
    // (the formation's layout is chosen for it; see config/disturbances.toml).
    assert_tensions_in_bounds(&r);
    // The scenario's own marks (phases recovered, tensions, no collision).
    assert_eq!(r["outcome"]["verdict"], "pass", "{}", r["outcome"]["marks"]);
    let phases = r["outcome"]["disturbances"].as_array().unwrap();
    assert_eq!(phases.len(), 4);
    for p in phases {
        let name = p["name"].as_str().unwrap();
        // Bounded while the force acts (a 5 N push on a 1.5 kg payload held by 8 cables).
        assert!(num(p, "max_position_error_m") < 0.5, "{name}: {p}");
        assert!(num(p, "max_orientation_error_deg") < 20.0, "{name}: {p}");
        // Back within 2 cm and 1 deg within 5 s of the end.
        assert_eq!(p["recovered"], true, "{name} did not recover: {p}");
    }
    // D1 really pushed: a 5 N step must move the payload visibly.
    assert!(
        num(&phases[0], "max_position_error_m") > 0.005,
        "{}",
        phases[0]
    );
}

#[test]
fn realtime_session_reports_every_contract_field() {
    let _g = serial();
    let r = session(&hover(), "realtime", Some(2.0), &out_dir("realtime"));
    let probe = acts_kit::rt::probe();
    for k in ["scenario", "mode", "duration_s", "uavs"] {
        assert!(!r[k].is_null(), "missing {k}");
    }
    assert_eq!(r["mode"], "realtime");
    for p in ["haptic", "generator", "controller", "plant"] {
        let s = &r["processes"][p];
        for k in ["period_us", "deadline_us", "cycles", "deadline_misses"] {
            assert!(s[k].is_number(), "{p}.{k}: {s}");
        }
        for k in ["wake_lateness_us", "compute_us", "input_age_us"] {
            for q in ["p50", "p99", "p999", "max"] {
                assert!(s[k][q].is_number(), "{p}.{k}.{q}: {s}");
            }
        }
        // 2 s at 1 kHz: wide margins, this machine is shared.
        let cycles = s["cycles"].as_u64().unwrap();
        assert!(cycles > 1000, "{p}: {cycles} cycles in 2 s");
        // The real-time options are on by default: the ones this machine permits are in force.
        let in_force: Vec<&str> = s["rt_options"]
            .as_array()
            .unwrap_or_else(|| panic!("{p}.rt_options: {s}"))
            .iter()
            .filter_map(|v| v.as_str())
            .collect();
        if probe.sched_fifo.is_ok() {
            assert!(in_force.contains(&"sched_fifo"), "{p}: {in_force:?}");
        }
        if probe.mlockall.is_ok() {
            assert!(in_force.contains(&"mlockall"), "{p}: {in_force:?}");
        }
    }
    for k in ["chain_latency_us", "machine_floor_us"] {
        for q in ["p50", "p99", "p999", "max"] {
            assert!(r[k][q].is_number(), "{k}.{q}");
        }
    }
    assert!(num(&r, "machine_floor_us.p50") > 0.0);
    for k in [
        "goal_reached",
        "time_to_goal_s",
        "min_obstacle_distance_m",
        "collisions",
        "tension_min_n",
        "tension_max_n",
        "max_orientation_error_deg",
        "payload_rms_tracking_error_m",
        "dib_active_s",
        "max_feedback_force_n",
    ] {
        assert!(r["outcome"].get(k).is_some(), "outcome.{k} missing");
    }
    assert_tensions_in_bounds(&r);
}

#[test]
fn sigkill_of_a_process_that_cannot_restart_stops_the_session_and_leaves_nothing_behind() {
    let _g = lockstep();
    // The plant is the world and the monitor the record: neither is restarted.
    for victim in ["plant", "monitor"] {
        let session = format!("killtest{victim}{}", std::process::id());
        let out = out_dir(&format!("kill_{victim}"));
        let child = spawn_long_hover(Some(&session), &out, true);
        // Wait until the session runs, then kill one process.
        let t0 = Instant::now();
        let pid = loop {
            if let Some(pid) = find_pid(victim, &session)
                && t0.elapsed() > Duration::from_millis(1500)
            {
                break pid;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(120),
                "session did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        signal(pid, libc::SIGKILL);
        let killed = Instant::now();
        let o = child.wait_with_output().unwrap();
        let stopped = killed.elapsed();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success(),
            "launcher exited 0 after {victim} was killed"
        );
        assert!(
            stderr.contains(&format!("`{victim}`")) && stderr.contains("SIGKILL"),
            "message does not name {victim}: {stderr}"
        );
        // Noticed within 100 ms, then up to 3 s grace for the others to stop.
        assert!(stopped < Duration::from_secs(10), "took {stopped:?}");
        for name in ["monitor", "plant", "controller", "generator", "haptic"] {
            assert!(find_pid(name, &session).is_none(), "{name} still running");
        }
        let left = leftovers(&session);
        assert!(left.is_empty(), "left behind: {left:?}");
    }
}

/// Starts a realtime hover session of `seconds`, stops `victim` (`kill -STOP`) for `stall`
/// 2.5 s after it started, resumes it (`kill -CONT`) and returns the report. The launcher's
/// stall watch is off for the victim (`stall_ms = 0`): this is the readers' hold alone.
fn stalled_session(victim: &str, stall: Duration, seconds: u32) -> serde_json::Value {
    let config = config_variant("hover.toml", &format!("hover_unwatched_{victim}"), |c| {
        if let Some(t) = match victim {
            "haptic" => Some(&mut c.processes.haptic),
            "generator" => Some(&mut c.processes.generator),
            "controller" => Some(&mut c.processes.controller),
            _ => None,
        } {
            t.stall_ms = 0.0;
        }
    });
    faulted_session("stop", victim, &config, seconds, |pid, _| {
        signal(pid, libc::SIGSTOP);
        std::thread::sleep(stall);
        signal(pid, libc::SIGCONT);
    })
    .0
}

/// Starts a realtime session of `config` for `seconds`, runs `fault` on `victim`'s pid (and
/// the session id) 2.5 s after it started, and returns the report and the launcher's stderr
/// once the session ended successfully.
fn faulted_session(
    label: &str,
    victim: &str,
    config: &std::path::Path,
    seconds: u32,
    fault: impl FnOnce(i32, &str),
) -> (serde_json::Value, String) {
    let session = format!("fault{label}{victim}{}", std::process::id());
    let out = out_dir(&format!("fault_{label}_{victim}"));
    let child = spawn_launch(
        &[
            "--config",
            config.to_str().unwrap(),
            "--mode",
            "realtime",
            "--duration",
            &seconds.to_string(),
            "--quiet",
            "--session",
            &session,
        ],
        &out,
        true,
    );
    let pid = wait_for_pid(victim, &session, Duration::from_secs(300));
    // 2.5 s into the session (launch.sh may have built the binaries first).
    std::thread::sleep(Duration::from_millis(2500));
    fault(pid, &session);
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        o.status.success(),
        "session failed after the fault of {victim}: {stderr}"
    );
    assert!(
        leftovers(&session).is_empty(),
        "left behind: {:?}",
        leftovers(&session)
    );
    (report(&out), stderr)
}

/// Realtime hover with the generator, then the controller, stopped for half a second: while
/// references stop, the controller (paced by the plant state) holds the payload closed loop;
/// while actuation stops, the UAVs' on-board hold does. On `kill -CONT` the interrupted wait
/// is retried and the session completes.
#[test]
fn a_stalled_generator_or_controller_holds_the_payload_and_the_session_goes_on() {
    let _g = serial();
    for victim in ["generator", "controller"] {
        let r = stalled_session(victim, Duration::from_millis(500), 6);
        assert_eq!(r["ended"], "completed", "{victim}");
        // Open loop, the payload drifts metres in half a second (plant failsafe test).
        let dev = num(&r, "outcome.max_position_error_m");
        assert!(
            dev < 0.05,
            "{victim}: payload moved {dev} m from its reference"
        );
        assert_tensions_in_bounds(&r);
        // The report names the fault: the victim's output fell silent for about the stall, a
        // reader noticed within 20 ms, and it recovered.
        let eps = r["faults"]["episodes"].as_array().expect("faults.episodes");
        // The longest silence is the injected one (scheduling may add short ones).
        let e = eps
            .iter()
            .filter(|e| e["kind"] == "silent" && e["process"] == victim)
            .max_by(|a, b| num(a, "duration_ms").total_cmp(&num(b, "duration_ms")))
            .unwrap_or_else(|| panic!("no silent {victim} in {eps:?}"));
        let d = num(e, "duration_ms");
        assert!((300.0..3000.0).contains(&d), "{victim} silent for {d} ms");
        let detect = num(e, "detection_latency_ms");
        assert!(detect <= 20.0, "{victim}: detected after {detect} ms");
        assert_eq!(e["recovered"], true);
        assert!(num(e, "max_payload_deviation_m") < 0.05);
    }
}

/// A process that cannot be started (acts-haptic, started last, here without its execute bit)
/// ends the launch with that reason, and the processes started before it are stopped: nothing
/// of the session is left running or under /dev/shm and /tmp/iceoryx2.
#[test]
fn a_process_that_cannot_start_stops_the_others_and_leaves_nothing_behind() {
    let _g = lockstep();
    built();
    let bins = out_dir("unstartable_bins");
    let release = target_dir().join("release");
    let names = ["monitor", "plant", "controller", "generator", "haptic"];
    for name in names {
        let bin = format!("acts-{name}");
        if name == "haptic" {
            std::fs::write(bins.join(&bin), "#!/bin/sh\n").unwrap();
        } else {
            std::os::unix::fs::symlink(release.join(&bin), bins.join(&bin)).unwrap();
        }
    }
    let session = format!("unstartable{}", std::process::id());
    let out = out_dir("unstartable");
    let o = spawn_launch(
        &[
            "--config",
            hover().to_str().expect("repo path is UTF-8"),
            "--mode",
            "lockstep",
            "--session",
            &session,
            "--quiet",
            "--bin-dir",
            bins.to_str().expect("repo path is UTF-8"),
        ],
        &out,
        true,
    )
    .wait_with_output()
    .expect("launcher");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{stderr}");
    assert!(
        stderr.contains("cannot start acts-haptic")
            && stderr.contains("the processes already started were stopped"),
        "{stderr}"
    );
    for n in names {
        assert!(find_pid(n, &session).is_none(), "{n} still runs");
    }
    assert!(
        leftovers(&session).is_empty(),
        "left behind: {:?}",
        leftovers(&session)
    );
}

/// A launcher killed with SIGKILL cannot stop its children itself: the parent-death signal
/// does, and every process of the session exits.
#[test]
fn a_killed_launcher_takes_its_children_with_it() {
    let _g = lockstep();
    let session = format!("orphans{}", std::process::id());
    let out = out_dir("killed_launcher");
    let mut child = spawn_long_hover(Some(&session), &out, false);
    wait_for_pid("haptic", &session, Duration::from_secs(300));
    std::thread::sleep(Duration::from_millis(1000));
    // launch.sh execs acts-launch: the child's pid is the launcher's.
    signal(child.id() as i32, libc::SIGKILL);
    child.wait().unwrap();
    let killed = Instant::now();
    let names = ["monitor", "plant", "controller", "generator", "haptic"];
    while names.iter().any(|n| find_pid(n, &session).is_some()) {
        assert!(
            killed.elapsed() < Duration::from_secs(10),
            "still running 10 s after the launcher died: {:?}",
            names
                .iter()
                .filter(|n| find_pid(n, &session).is_some())
                .collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // The launcher could not clean up: the session's last process did.
    assert!(
        leftovers(&session).is_empty(),
        "left behind: {:?}",
        leftovers(&session)
    );
}

/// Realtime hover with the generator killed (SIGKILL): the launcher restarts it, it rejoins
/// from the measured pose (no jump in the reference), and the session completes.
#[test]
fn a_killed_generator_is_restarted_and_rejoins_without_a_jump() {
    let _g = serial();
    let (r, _) = faulted_session("kill", "generator", &hover(), 6, |pid, _| {
        signal(pid, libc::SIGKILL);
    });
    assert_eq!(r["ended"], "completed");
    let dev = num(&r, "outcome.max_position_error_m");
    assert!(dev < 0.05, "payload {dev} m from its reference");
    assert_tensions_in_bounds(&r);
    let eps = r["faults"]["episodes"].as_array().expect("faults.episodes");
    let e = eps
        .iter()
        .filter(|e| e["kind"] == "silent" && e["process"] == "generator")
        .max_by(|a, b| num(a, "duration_ms").total_cmp(&num(b, "duration_ms")))
        .unwrap_or_else(|| panic!("no silent generator in {eps:?}"));
    assert_eq!(e["recovered"], true, "{e}");
    assert!(num(e, "max_payload_deviation_m") < 0.05, "{e}");
    // The launcher's account: one restart of the generator, why, when, and its downtime (the
    // silence around it).
    let restarts = r["faults"]["restarts"].as_array().expect("faults.restarts");
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    let x = &restarts[0];
    assert_eq!(x["process"], "generator");
    assert_eq!(x["cause"], "died");
    assert!(x["detail"].as_str().unwrap().contains("SIGKILL"), "{x}");
    let at = num(x, "at_s");
    assert!((1.0..5.0).contains(&at), "restart at {at} s: {x}");
    assert_eq!(num(x, "downtime_ms"), num(e, "duration_ms"), "{x}");
    assert_eq!(r["faults"]["restart_counts"]["generator"], 1);
    assert_eq!(r["faults"]["restart_counts"]["controller"], 0);
}

/// Realtime hover with the generator stopped (`kill -STOP`, never resumed): the launcher's
/// stall watch notices it ran no cycle for `processes.generator.stall_ms` (20 ms) although the
/// plant state kept coming, kills it and restarts it; it rejoins and the session completes.
/// The report lists the restart as a stall.
#[test]
fn a_stalled_generator_is_killed_and_restarted() {
    let _g = serial();
    let mut back_after = None;
    let (r, stderr) = faulted_session("stall", "generator", &hover(), 6, |pid, session| {
        signal(pid, libc::SIGSTOP);
        let t0 = Instant::now();
        // Until the restarted generator runs (its pid differs from the stopped one's).
        while find_pid("generator", session).is_none_or(|p| p == pid) {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "the stopped generator was not replaced"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        back_after = Some(t0.elapsed());
    });
    // Wide margins: the machine is shared (20 ms watch + a process start).
    let back = back_after.expect("replaced");
    assert!(back < Duration::from_secs(2), "replaced after {back:?}");
    assert!(
        stderr.contains("process `generator` stalled for"),
        "the launcher did not say so: {stderr}"
    );
    assert_eq!(r["ended"], "completed");
    let dev = num(&r, "outcome.max_position_error_m");
    assert!(dev < 0.05, "payload {dev} m from its reference");
    assert_tensions_in_bounds(&r);
    let restarts = r["faults"]["restarts"].as_array().expect("faults.restarts");
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    let x = &restarts[0];
    assert_eq!(x["process"], "generator");
    assert_eq!(x["cause"], "stalled", "{x}");
    assert!(
        x["detail"].as_str().unwrap().starts_with("no cycle for"),
        "{x}"
    );
    let down = num(x, "downtime_ms");
    assert!(down < 2000.0, "generator silent for {down} ms: {x}");
    assert_eq!(r["faults"]["restart_counts"]["generator"], 1);
}

/// `scripts/restart-soak.sh` with 20 cycles: the generator killed 20 times in one realtime
/// session, each time after its restart ran again; the session completes, the report counts the
/// restarts and nothing of the session is left, nor do its entries grow meanwhile (the script
/// judges all of it; 100 cycles are in measurements.md).
#[test]
fn twenty_kill_restart_cycles_leave_nothing_behind() {
    let _g = serial();
    let out = out_dir("restart_soak");
    built();
    let o = script("restart-soak.sh")
        .args(["--cycles", "20", "--victim", "generator", "--out"])
        .arg(&out)
        .current_dir(repo())
        .output()
        .expect("run scripts/restart-soak.sh");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && stdout.contains("soak: pass"),
        "soak failed ({}):\n{stdout}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let r = report(&out);
    assert_eq!(
        r["faults"]["restart_counts"]["generator"], 20,
        "{}",
        r["faults"]
    );
}

/// `scripts/rt-check.sh`: the permitted options, the bare timer's floor, and a line per CPU
/// on its periodic interrupt (found or not, named by CPU).
#[test]
fn rt_check_reports_the_floor_and_the_tick_of_every_cpu() {
    let _g = serial();
    built();
    let o = script("rt-check.sh")
        .args(["--seconds", "1"])
        .output()
        .expect("run scripts/rt-check.sh");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{}:\n{stdout}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let floor = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("with those options"))
        .unwrap_or_else(|| panic!("no floor line:\n{stdout}"));
    assert!(floor.contains("(1000 wakes"), "{floor}");
    let (_, ticks) = stdout
        .split_once("periodic interrupt of each CPU")
        .unwrap_or_else(|| panic!("no tick section:\n{stdout}"));
    let lines: Vec<&str> = ticks
        .lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with("CPU "))
        .collect();
    // Where affinity is permitted: one line per CPU the affinity line counts, each measured
    // (a CPU that could not be, "not measured: ...", fails). Elsewhere pinning may fail.
    let allowed = stdout
        .lines()
        .find(|l| l.contains("CPU affinity           permitted ("))
        .and_then(|l| {
            l.split('(')
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<usize>()
                .ok()
        });
    for l in &lines {
        let measured = l.contains(" a second at ") || l.contains("none found");
        assert!(
            measured || (allowed.is_none() && l.contains("not measured")),
            "{l}"
        );
    }
    match allowed {
        Some(n) => assert_eq!(lines.len(), n, "{stdout}"),
        None => assert!(!lines.is_empty(), "{stdout}"),
    }
}

/// The `held` episodes of `process` in a report's `faults`.
fn held_episodes<'a>(r: &'a serde_json::Value, process: &str) -> Vec<&'a serde_json::Value> {
    r["faults"]["episodes"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter(|e| e["kind"] == "held" && e["process"] == process)
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn nan_and_garbage_samples_are_refused_counted_and_survived() {
    let _g = lockstep();
    // Lockstep hover; one process publishes bad samples for 0.2 s at 3 s (config [[inject]]):
    // each of its readers refuses all 200 (and holds), the session goes on, the payload stays.
    let cases = [
        ("controller", acts_config::InjectKind::Nan, &["plant"][..]),
        (
            "generator",
            acts_config::InjectKind::Garbage,
            &["controller"][..],
        ),
        // A bad measured state: the controller holds, then leaves the vehicles to their
        // on-board hold (withheld actuation), which the plant then flies.
        (
            "plant",
            acts_config::InjectKind::Nan,
            &["haptic", "generator", "controller"][..],
        ),
    ];
    for (process, kind, readers) in cases {
        let name = format!("injected_{process}");
        let cfg = config_variant("hover.toml", &name, |c| {
            c.duration_s = 5.0;
            c.inject.push(acts_config::Inject {
                process: process.into(),
                kind,
                at_s: 3.0,
                for_s: (kind != acts_config::InjectKind::Crash).then_some(0.2),
            });
        });
        let r = session(&cfg, "lockstep", None, &out_dir(&name));
        assert_eq!(r["ended"], "completed", "{process}");
        // Not frozen: every process ran every tick.
        for p in ["haptic", "generator", "controller", "plant"] {
            assert_eq!(
                r["processes"][p]["cycles"].as_u64(),
                Some(5000),
                "{process}: {p}"
            );
        }
        for reader in readers {
            // Counted: one held cycle per bad sample, one episode from 3 s.
            let held = r["processes"][*reader]["stale_cycles"].as_u64().unwrap();
            assert!(
                (200..=201).contains(&held),
                "{process}: {reader} held {held} cycles"
            );
            let e = held_episodes(&r, reader);
            let from = e[0]["from_s"].as_f64().unwrap();
            assert!(
                (from - 3.0).abs() < 0.01,
                "{process}: {reader} held from {from} s"
            );
        }
        // Survived: within the campaign's 5 cm, cables taut, nothing hit.
        for e in r["faults"]["episodes"].as_array().unwrap() {
            let moved = e["max_payload_deviation_m"].as_f64().unwrap();
            assert!(moved < 0.05, "{process}: payload moved {moved} m in {e}");
        }
        assert_tensions_in_bounds(&r);
        assert_eq!(num(&r, "outcome.collisions"), 0.0);
        let bad = r["samples_seen"][match process {
            "controller" => "actuation_invalid",
            "generator" => "reference_invalid",
            _ => "plant_state_invalid",
        }]
        .as_u64();
        assert_eq!(
            bad,
            Some(200),
            "{process}: the monitor's count of bad samples"
        );
    }
}

/// Lockstep: a stalled controller stops virtual time with it (the chain waits; every sample is
/// delivered), so nothing moves while it is stopped and, once it resumes, the session ends with
/// the outcome of an undisturbed one, to the last bit. (The plant's hold under a stall is
/// realtime's business: see the test above.)
#[test]
fn a_stalled_controller_in_lockstep_pauses_virtual_time_and_changes_nothing() {
    let _g = lockstep();
    let undisturbed = session(&hover(), "lockstep", Some(30.0), &out_dir("lockstep_calm"));
    let session_id = format!("lockstall{}", std::process::id());
    let out = out_dir("lockstep_stalled");
    let config = hover();
    let child = spawn_launch(
        &[
            "--config",
            config.to_str().unwrap(),
            "--mode",
            "lockstep",
            "--duration",
            "30",
            "--quiet",
            "--session",
            &session_id,
        ],
        &out,
        true,
    );
    let pid = wait_for_pid("controller", &session_id, Duration::from_secs(300));
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid, libc::SIGCONT);
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stalled = report(&out);
    assert_eq!(stalled["ended"], "completed");
    assert_eq!(stalled["outcome"], undisturbed["outcome"]);
    assert!(leftovers(&session_id).is_empty());
}

/// `controller.anchor = "com"`: the controller as the paper states it under Assumption 1, the
/// cable anchor taken at the UAV's centre of mass. The UAVs then hold their centres of mass
/// where the anchors belong, so the payload hangs about one anchor offset (5 cm, along the
/// tilted UAVs' body z) below its reference; the cables stay taut and within bounds.
#[test]
fn under_assumption_1_the_payload_hangs_one_anchor_offset_low() {
    let _g = lockstep();
    let cfg = config_variant("hover.toml", "hover_assumption_1", |c| {
        c.controller.anchor = acts_config::AnchorModel::CentreOfMass;
        c.marks.max_rms_position_error_m = None;
    });
    let r = session(&cfg, "lockstep", Some(5.0), &out_dir("hover_assumption_1"));
    assert_eq!(r["ended"], "completed");
    assert_tensions_in_bounds(&r);
    let offset = 0.05;
    let e = num(&r, "outcome.max_position_error_m");
    assert!(
        e > 0.6 * offset && e < 1.4 * offset,
        "payload {e} m off its reference (anchor offset {offset} m)"
    );
}
