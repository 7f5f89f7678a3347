//! End-to-end: a recorded session re-run from its recording alone reproduces it.

use acts_recording::Item;
use acts_shm_types::{Actuation, HapticCommand, Header, PlantState, Reference};
use acts_tests::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

/// The four streams of a recording, in recorded order.
#[derive(Default)]
struct Streams {
    commands: Vec<(Header, HapticCommand)>,
    references: Vec<(Header, Reference)>,
    actuations: Vec<(Header, Actuation)>,
    states: Vec<(Header, PlantState)>,
}

fn streams(recording: &Path) -> Streams {
    let bytes = std::fs::read(recording).unwrap();
    let mut s = Streams::default();
    let c = acts_recording::read(&bytes, |item| match item {
        Item::Command(h, x) => s.commands.push((*h, *x)),
        Item::Reference(h, x) => s.references.push((*h, *x)),
        Item::Actuation(h, x) => s.actuations.push((*h, *x)),
        Item::State(h, x) => s.states.push((*h, *x)),
        _ => {}
    });
    assert!(c.error.is_none(), "{}: {:?}", recording.display(), c.error);
    s
}

/// What a lockstep replay rests on: each process computed the sample of tick k from the inputs
/// of tick k (the plant's state k+1 from the actuation of tick k), and, with `every_tick`, the
/// recording holds one sample per tick. Names the first sample of `s` that was not, with its
/// header.
fn each_sample_from_its_own_tick(s: &Streams, every_tick: bool) -> Result<(), String> {
    fn check<T>(
        name: &str,
        v: &[(Header, T)],
        inputs: &[&str],
        want: impl Fn(u64) -> Option<u64>,
        every_tick: bool,
    ) -> Result<(), String> {
        for (k, (h, _)) in v.iter().enumerate() {
            if every_tick && h.tick != k as u64 {
                return Err(format!("{name} #{k} has tick {}: {h:?}", h.tick));
            }
            for (i, input) in inputs.iter().enumerate() {
                if let Some(t) = want(h.tick)
                    && (h.inputs[i].tick, h.inputs[i].seq) != (t, t)
                {
                    return Err(format!(
                        "{name} of tick {} was computed from {input} of tick {} (seq {}), \
                         not of tick {t}: {h:?}",
                        h.tick, h.inputs[i].tick, h.inputs[i].seq
                    ));
                }
            }
        }
        Ok(())
    }
    let e = every_tick;
    check("the command", &s.commands, &["the state"], Some, e)?;
    // The generator reads the actuation only to rejoin: not checked.
    let inputs = ["the command", "the state"];
    check("the reference", &s.references, &inputs, Some, e)?;
    let inputs = ["the reference", "the state"];
    check("the actuation", &s.actuations, &inputs, Some, e)?;
    check(
        "the state",
        &s.states,
        &["the actuation"],
        |k| k.checked_sub(1),
        e,
    )
}

/// Per stream, the first tick at which two recordings of one session differ.
fn first_differences(a: &Streams, b: &Streams) -> String {
    fn first<T: PartialEq>(name: &str, a: &[(Header, T)], b: &[(Header, T)]) -> String {
        let differs = a.iter().zip(b).position(|((ha, xa), (hb, xb))| {
            ha.tick != hb.tick || ha.flags != hb.flags || xa != xb
        });
        match differs {
            Some(i) => format!("{name}: first differs at #{i}: {:?} / {:?}", a[i].0, b[i].0),
            None if a.len() != b.len() => format!("{name}: {} against {}", a.len(), b.len()),
            None => format!("{name}: the same"),
        }
    }
    [
        first("commands", &a.commands, &b.commands),
        first("references", &a.references, &b.references),
        first("actuations", &a.actuations, &b.actuations),
        first("states", &a.states, &b.states),
    ]
    .join("\n")
}

#[test]
fn replay_reproduces_a_session_with_the_virtual_operator() {
    let _g = lockstep();
    // The operator's first push, the DIB and the shrink happen in the first 12 s.
    let cfg = repo().join("config/passage.toml");
    let a_dir = out_dir("replay_original");
    let a = session(&cfg, "lockstep", Some(12.0), &a_dir);
    assert!(num(&a, "outcome.dib_active_s") > 0.0, "{}", a["outcome"]);
    let rec_a = streams(&a_dir.join("session.mcap"));
    if let Err(e) = each_sample_from_its_own_tick(&rec_a, true) {
        panic!("the original session: {e}");
    }
    let b_dir = out_dir("replay_rerun");
    let o = launch(&[
        "--replay",
        a_dir.join("session.mcap").to_str().unwrap(),
        "--out",
        b_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let b = report(&b_dir);
    assert_eq!(b["meta"]["driver"], "replay");
    let rec_b = streams(&b_dir.join("session.mcap"));
    if let Err(e) = each_sample_from_its_own_tick(&rec_b, true) {
        panic!("the replay: {e}");
    }
    // The operator's commands as they were, and from them the same session to the last bit.
    let states = |r: &Streams| r.states.iter().map(|(_, x)| *x).collect::<Vec<_>>();
    assert!(
        a["outcome"] == b["outcome"] && states(&rec_a) == states(&rec_b),
        "the replay differs from the original:\n{}\noriginal: {}\nreplay: {}",
        first_differences(&rec_a, &rec_b),
        a["outcome"],
        b["outcome"]
    );
    // One command per tick of the 12 s at 1 kHz: the replay had every one.
    assert_eq!(rec_a.commands.len(), 12_000);
}

/// The check above on a made-up recording of three ticks: whole, it passes; with the
/// controller's plant state one tick old, or a tick recorded twice, it names the sample.
#[test]
fn a_sample_made_from_another_ticks_input_is_named() {
    fn at<T: Default>(tick: u64, inputs: &[u64]) -> (Header, T) {
        let mut h = Header {
            seq: tick,
            tick,
            input_count: inputs.len() as u32,
            ..Default::default()
        };
        for (i, &t) in inputs.iter().enumerate() {
            h.inputs[i].tick = t;
            h.inputs[i].seq = t;
        }
        (h, T::default())
    }
    let whole = || Streams {
        commands: (0..3).map(|k| at(k, &[k])).collect(),
        references: (0..3)
            .map(|k| at(k, &[k, k, k.saturating_sub(1)]))
            .collect(),
        actuations: (0..3).map(|k| at(k, &[k, k])).collect(),
        states: (0..3).map(|k| at(k, &[k.saturating_sub(1)])).collect(),
    };
    assert_eq!(each_sample_from_its_own_tick(&whole(), true), Ok(()));
    let mut old_state = whole();
    old_state.actuations[2] = at(2, &[2, 1]);
    let e = each_sample_from_its_own_tick(&old_state, true).unwrap_err();
    assert!(
        e.starts_with("the actuation of tick 2 was computed from the state of tick 1"),
        "{e}"
    );
    let mut twice = whole();
    twice.commands.insert(1, at(0, &[0]));
    let e = each_sample_from_its_own_tick(&twice, true).unwrap_err();
    assert!(e.starts_with("the command #1 has tick 0"), "{e}");
}

/// The children of `pid` with their command names.
fn children(pid: u32) -> Vec<(i32, String)> {
    let list =
        std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    list.split_whitespace()
        .filter_map(|c| {
            let comm = std::fs::read_to_string(format!("/proc/{c}/comm")).ok()?;
            Some((c.parse().ok()?, comm.trim().to_string()))
        })
        .collect()
}

/// A lockstep session whose monitor keeps stopping computes what an undisturbed one does.
/// A publisher hands a sample to its readers one after another and, in lockstep, waits at a
/// reader whose queue is full: with the monitor stopped, the plant's state of tick k can sit
/// in the haptic loop's queue, which then makes the command k, but not yet in the controller's.
/// For that order of readers the generator and the controller subscribe last (they are held
/// at start-up); then the monitor is stopped for 0.3 s in every 0.6 s.
#[test]
fn a_monitor_that_keeps_stopping_changes_nothing_the_lockstep_chain_computes() {
    let _g = lockstep();
    let cfg = repo().join("config/passage.toml");
    let calm = session(&cfg, "lockstep", Some(12.0), &out_dir("monitor_calm"));
    let out = out_dir("monitor_stopping");
    let mut child = spawn_launch(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--mode",
            "lockstep",
            "--duration",
            "12",
            "--quiet",
        ],
        &out,
        false,
    );
    // launch.sh execs the launcher: its children are the session's processes, each caught as
    // soon as it is started.
    let t0 = Instant::now();
    let mut held: BTreeMap<String, i32> = BTreeMap::new();
    while held.len() < 2 {
        for (pid, comm) in children(child.id()) {
            if matches!(comm.as_str(), "acts-generator" | "acts-controller")
                && !held.contains_key(&comm)
            {
                signal(pid, libc::SIGSTOP);
                held.insert(comm, pid);
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no session started");
        std::thread::sleep(Duration::from_micros(100));
    }
    std::thread::sleep(Duration::from_millis(1500));
    for pid in held.values() {
        signal(*pid, libc::SIGCONT);
    }
    let monitor = children(child.id())
        .into_iter()
        .find_map(|(pid, comm)| (comm == "acts-monitor").then_some(pid))
        .expect("the session's monitor");
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        signal(monitor, libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(300));
        signal(monitor, libc::SIGCONT);
        std::thread::sleep(Duration::from_millis(300));
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the session did not end"
        );
    };
    assert!(status.success(), "{status}");
    let stopping = report(&out);
    // Not every tick: a monitor stopped as the held controller starts misses actuations once
    // the new connection's queue is full, as it had not attached (see architecture.md, QoS).
    // The report counts them (samples_seen.actuation_lost).
    let s = streams(&out.join("session.mcap"));
    if let Err(e) = each_sample_from_its_own_tick(&s, false) {
        panic!("with the monitor stopping: {e}");
    }
    assert_eq!(calm["outcome"], stopping["outcome"]);
    // Missed actuations are named where the user looks: the report's count, and the
    // controller's log at the first one the monitor lacks.
    let lost = stopping["samples_seen"]["actuation_lost"].as_u64().unwrap();
    let log = std::fs::read_to_string(out.join("logs/controller.log")).unwrap();
    let first_gap = s
        .actuations
        .windows(2)
        .find(|w| w[1].0.seq > w[0].0.seq + 1)
        .map(|w| w[0].0.seq + 1);
    match first_gap {
        Some(seq) => {
            assert!(lost > 0, "a gap at {seq} the report does not count");
            let line = format!("acts/actuation: sample {seq} reached 2 of 3 readers");
            assert!(
                log.contains(&line),
                "no {line:?} in the controller's log:\n{log}"
            );
        }
        None => {
            assert_eq!(lost, 0);
            assert!(!log.contains("readers"), "{log}");
        }
    }
}
