//! End-to-end: the session recording (issue "Hardware-in-the-loop sessions: recording, live 3D
//! view, replay, figures"). Lockstep sessions of a few seconds, read back with the mcap crate.

use acts_recording::codec;
use acts_recording::{self as recording, topic};
use acts_shm_types::{Actuation, CycleStats, HapticCommand, Header, PlantState, Reference};
use acts_tests::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn hover() -> std::path::PathBuf {
    repo().join("config/hover.toml")
}

const SERVICES: [(&str, &str); 4] = [
    (topic::PLANT_STATE, "plant_state"),
    (topic::REFERENCE, "reference"),
    (topic::HAPTIC_COMMAND, "haptic_command"),
    (topic::ACTUATION, "actuation"),
];

/// Every topic a session records.
fn topics() -> Vec<String> {
    let mut t: Vec<String> = SERVICES.iter().map(|(t, _)| t.to_string()).collect();
    for p in ["haptic", "generator", "controller", "plant"] {
        t.push(topic::stats(p));
    }
    t.push(topic::MACHINE_FLOOR.into());
    t.push(topic::SCENE.into());
    t
}

/// The header of a recorded acts sample, decoded by its topic.
fn header_of(t: &str, data: &[u8]) -> Option<Header> {
    Some(match t {
        topic::PLANT_STATE => codec::decode_sample::<PlantState>(data).unwrap().0,
        topic::REFERENCE => codec::decode_sample::<Reference>(data).unwrap().0,
        topic::HAPTIC_COMMAND => codec::decode_sample::<HapticCommand>(data).unwrap().0,
        topic::ACTUATION => codec::decode_sample::<Actuation>(data).unwrap().0,
        _ if t.starts_with(topic::STATS_PREFIX) => {
            codec::decode_sample::<CycleStats>(data).unwrap().0
        }
        _ => return None,
    })
}

#[derive(Default, Debug)]
struct Seen {
    count: u64,
    first: Option<Header>,
    last: Option<Header>,
}

/// Reads every message with the mcap crate's own stream (no acts reader involved).
fn read_back(path: &Path) -> (BTreeMap<String, Seen>, Option<String>) {
    let bytes = std::fs::read(path).unwrap();
    let mut seen: BTreeMap<String, Seen> = BTreeMap::new();
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let mut error = None;
    for m in mcap::MessageStream::new_with_options(&bytes, opts).unwrap() {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        };
        let s = seen.entry(m.channel.topic.clone()).or_default();
        s.count += 1;
        if let Some(h) = header_of(&m.channel.topic, &m.data) {
            s.first.get_or_insert(h);
            s.last = Some(h);
        }
    }
    (seen, error)
}

fn stamp_matches(h: &Header, j: &Value) -> bool {
    j["seq"].as_u64() == Some(h.seq)
        && j["tick"].as_u64() == Some(h.tick)
        && j["publish_ns"].as_u64() == Some(h.publish_ns)
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn lockstep_recording_holds_every_sample_and_regenerates_the_report() {
    let _g = lockstep();
    let out = out_dir("recording");
    let secs = 3.0;
    let r = session(&hover(), "lockstep", Some(secs), &out);
    assert_eq!(r["ended"], "completed");
    let file = out.join(recording::FILE_NAME);
    let (seen, error) = read_back(&file);
    assert_eq!(error, None, "a closed recording reads to its end");

    // Every channel is there and every sample of every service was recorded.
    let names: Vec<&String> = seen.keys().collect();
    let mut want = topics();
    want.sort();
    assert_eq!(names, want.iter().collect::<Vec<_>>());
    let ticks = (secs * 1000.0) as u64;
    for (t, key) in SERVICES {
        let s = &seen[t];
        assert_eq!(Some(s.count), r["samples_seen"][key].as_u64(), "{t}");
        assert_eq!(s.count, ticks, "{t}: one sample per tick");
        assert_eq!(r["samples_seen"][format!("{key}_lost")], 0);
    }
    // The report's per-channel counts and first/last stamps are those of the file.
    let ch = &r["recording"]["channels"];
    let mut total = 0;
    for (t, s) in &seen {
        assert_eq!(ch[t]["messages"].as_u64(), Some(s.count), "{t}");
        total += s.count;
        if let (Some(f), Some(l)) = (&s.first, &s.last) {
            assert!(stamp_matches(f, &ch[t]["first"]), "{t}: {f:?} vs {}", ch[t]);
            assert!(stamp_matches(l, &ch[t]["last"]), "{t}: {l:?} vs {}", ch[t]);
        }
    }
    assert_eq!(r["recording"]["messages"].as_u64(), Some(total));
    assert_eq!(r["recording"]["complete"], true);
    let ps = &seen[topic::PLANT_STATE];
    assert_eq!(ps.first.unwrap().tick, 0);
    assert_eq!(ps.last.unwrap().tick, ticks - 1);
    // Stats: the final snapshot of each process is the last message of its channel.
    for p in ["haptic", "generator", "controller", "plant"] {
        assert!(seen[&topic::stats(p)].last.unwrap().is_end(), "{p}");
    }
    // The summary (written at close) agrees.
    let bytes = std::fs::read(&file).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert_eq!(summary.stats.unwrap().message_count, total);

    // Self-sufficient for replay: the config (whose hash is the session's), the session
    // metadata, and the operator commands with their headers.
    let head = recording::head(&bytes);
    let cfg = acts_config::Config::parse(&head.config_text().unwrap()).unwrap();
    assert_eq!(cfg.hash_hex(), r["meta"]["config_hash"].as_str().unwrap());
    assert_eq!(cfg.duration_s, secs);
    let meta = &head.metadata[recording::META_SESSION];
    for k in [
        "scenario",
        "config_hash",
        "seed",
        "git_revision",
        "machine",
        "start_unix_s",
        "driver",
        "mode",
    ] {
        assert!(!meta[k].is_empty(), "acts.session has no {k}: {meta:?}");
    }
    assert_eq!(meta["mode"], "lockstep");
    assert_eq!(head.metadata[recording::META_END]["ended"], "completed");
    let cmds = &seen[topic::HAPTIC_COMMAND];
    assert_eq!(cmds.first.unwrap().seq, 0);
    assert_eq!(cmds.last.unwrap().seq, ticks - 1);

    // scripts/report.sh regenerates the same report from the recording alone.
    let again = out_dir("recording_report");
    built();
    let o = script("report.sh")
        .arg(&file)
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "report.sh: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r2 = report(&again);
    assert_eq!(
        r2, r,
        "the report from the recording differs from the monitor's"
    );
    let text = std::fs::read_to_string(again.join("report.txt")).unwrap();
    assert!(text.contains("payload RMS tracking error"));
    for f in [
        "latency",
        "jitter",
        "inputs_translation",
        "inputs_rotation",
        "tracking",
        "feedback",
        "formation",
        "scene_top",
    ] {
        let p = again.join("figures").join(format!("{f}.png"));
        let (w, h) = png_size(&p);
        assert!(w >= 1200 && h >= 600, "{f}: {w}x{h}");
        // A drawn figure (axes, text, lines) compresses far worse than a blank page.
        let len = std::fs::metadata(&p).unwrap().len();
        assert!(len > 25_000, "{f}.png is only {len} bytes");
    }
    // No disturbances in hover: no disturbance figure.
    assert!(!again.join("figures/disturbances.png").exists());

    // --csv: every series a tick a row, and the actuation's columns mean what they say: in
    // hover the cables' wrench carries the payload's weight, and each simulated cable holds
    // the tension the controller asked of it.
    let series = out_dir("recording_csv");
    let w = acts_report::run_with(&file, &series, true).unwrap();
    assert_eq!(w.series.len(), 4);
    let table = |name: &str| -> (Vec<String>, Vec<Vec<f64>>) {
        let text = std::fs::read_to_string(series.join("series").join(name)).unwrap();
        let mut lines = text.lines();
        let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert!(rows.iter().all(|r| r.len() == head.len()), "{name}: ragged");
        (head, rows)
    };
    let (sh, states) = table("state.csv");
    let (ah, acts) = table("actuation.csv");
    let (_, refs) = table("reference.csv");
    let (_, cmds) = table("command.csv");
    for (name, n) in [
        ("state", states.len()),
        ("actuation", acts.len()),
        ("reference", refs.len()),
        ("command", cmds.len()),
    ] {
        assert_eq!(n as u64, ticks, "{name}.csv: one row a tick");
    }
    let m = cfg.uavs();
    let col = |h: &[String], name: &str| h.iter().position(|c| c == name).unwrap();
    assert_eq!(
        ah.iter()
            .filter(|c| c.starts_with("tension_ref_n_"))
            .count(),
        m
    );
    let weight = cfg.system.payload.mass * 9.81;
    let (fz, mut gap, mut asked, mut n) = (col(&ah, "force_z"), 0.0, 0.0, 0.0);
    for (s, a) in states.iter().zip(&acts).filter(|(s, _)| s[0] >= 1.0) {
        assert_eq!(s[0], a[0], "state and actuation rows of one tick");
        assert!(
            (a[fz] - weight).abs() < 0.01 * weight,
            "force_z {} at t = {}",
            a[fz],
            a[0]
        );
        for i in 0..m {
            let t = s[col(&sh, &format!("tension_n_{i}"))];
            let t_ref = a[col(&ah, &format!("tension_ref_n_{i}"))];
            gap += (t - t_ref).abs();
            asked += t_ref;
            n += 1.0;
        }
    }
    assert!(
        gap / n < 0.02 * asked / n,
        "cables {} N off the {} N asked",
        gap / n,
        asked / n
    );
    let held = col(&ah, "holding");
    assert!(acts.iter().all(|a| a[held] == 0.0), "a hover never holds");
}

#[test]
fn sigkill_of_the_monitor_leaves_a_readable_recording() {
    let _g = lockstep();
    let session = format!("reckill{}", std::process::id());
    let out = out_dir("recording_kill");
    let file = out.join(recording::FILE_NAME);
    let mut child = spawn_long_hover(Some(&session), &out, false);
    // Several chunks on disk (1 MiB of samples each), then SIGKILL mid-session.
    let t0 = Instant::now();
    let pid = loop {
        let size = std::fs::metadata(&file).map_or(0, |m| m.len());
        if size > 4 << 20
            && let Some(pid) = find_pid("monitor", &session)
        {
            break pid;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "session did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let k = Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let st = child.wait().unwrap();
    assert!(!st.success(), "the launcher must report the dead monitor");

    let (seen, _error) = read_back(&file);
    let bytes = std::fs::read(&file).unwrap();
    assert!(
        mcap::Summary::read(&bytes).is_err() || mcap::Summary::read(&bytes).unwrap().is_none(),
        "a killed monitor wrote no summary"
    );
    let states = seen.get(topic::PLANT_STATE).map_or(0, |s| s.count);
    assert!(states > 200, "only {states} plant states readable");
    for (t, _) in SERVICES {
        assert!(seen.contains_key(t), "{t} missing from the cut recording");
    }
    // The states are complete up to the cut: no gap in their sequence.
    let s = &seen[topic::PLANT_STATE];
    assert_eq!(s.first.unwrap().seq, 0);
    assert_eq!(s.last.unwrap().seq + 1, s.count);

    // The report tool reads it too and says it was cut short.
    let again = out_dir("recording_kill_report");
    let w = acts_report::run(&file, &again).unwrap();
    assert!(!w.complete);
    let r = report(&again);
    assert_eq!(r["ended"], "truncated");
    assert_eq!(r["recording"]["complete"], false);
    assert_eq!(r["samples_seen"]["plant_state"].as_u64(), Some(states));
    assert!(again.join("figures/tracking.png").exists());
}

#[test]
fn ctrl_c_closes_the_recording() {
    let _g = lockstep();
    let out = out_dir("recording_ctrl_c");
    let file = out.join(recording::FILE_NAME);
    // launch.sh execs acts-launch: the child's pid is the launcher's.
    let mut child = spawn_long_hover(None, &out, false);
    let t0 = Instant::now();
    while std::fs::metadata(&file).map_or(0, |m| m.len()) < 2 << 20 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "session did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // What a terminal's Ctrl-C sends the launcher.
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(130), "interrupted sessions exit 130");
    let r = report(&out);
    assert_eq!(r["ended"], "interrupted");
    assert_eq!(r["recording"]["complete"], true);
    let (seen, error) = read_back(&file);
    assert_eq!(error, None);
    let bytes = std::fs::read(&file).unwrap();
    assert!(
        mcap::Summary::read(&bytes).unwrap().is_some(),
        "closed with its summary"
    );
    assert_eq!(
        Some(seen[topic::PLANT_STATE].count),
        r["samples_seen"]["plant_state"].as_u64()
    );
    let again = out_dir("recording_ctrl_c_report");
    acts_report::run(&file, &again).unwrap();
    assert_eq!(report(&again), r);
}

#[test]
fn live_view_serves_the_scene_and_recording_can_be_off() {
    let _g = lockstep();
    let port = 20_000 + (std::process::id() % 20_000) as u16;
    let cfg = config_variant("hover.toml", "live_no_record", |c| {
        c.monitor.record = false;
        c.monitor.live_port = Some(port);
    });
    let out = out_dir("live");
    let mut child = spawn_launch(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--mode",
            "lockstep",
            "--duration",
            "30",
            // Unrecorded, it would take both CPUs and spin beside the other lockstep tests.
            "--lockstep-cpus",
            "1",
            "--quiet",
        ],
        &out,
        false,
    );
    let url = format!("ws://127.0.0.1:{port}");
    let t0 = Instant::now();
    let mut ws = loop {
        let mut req =
            tungstenite::client::IntoClientRequest::into_client_request(url.as_str()).unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        match tungstenite::connect(req) {
            Ok((ws, _)) => break ws,
            Err(_) if t0.elapsed() < Duration::from_secs(120) => {
                std::thread::sleep(Duration::from_millis(50))
            }
            Err(e) => panic!("no live view on {url}: {e}"),
        }
    };
    // serverInfo, then the channel advertisements; subscribe to the scene.
    let mut channels: BTreeMap<String, u64> = BTreeMap::new();
    let mut got_scene = false;
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline && !got_scene {
        match ws.read().unwrap() {
            tungstenite::Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        let topic = c["topic"].as_str().unwrap().to_string();
                        channels.insert(topic.clone(), c["id"].as_u64().unwrap());
                        if topic == topic::SCENE {
                            assert_eq!(c["schemaName"], "foxglove.SceneUpdate");
                            let sub = serde_json::json!({"op": "subscribe",
                                "subscriptions": [{"id": 7, "channelId": c["id"]}]});
                            ws.send(tungstenite::Message::Text(sub.to_string().into()))
                                .unwrap();
                        }
                    }
                }
            }
            // Message data: opcode 1, subscription id (u32 LE), log time, payload.
            tungstenite::Message::Binary(b)
                if b[0] == 1 && u32::from_le_bytes([b[1], b[2], b[3], b[4]]) == 7 =>
            {
                got_scene = b.len() > 13 + 100;
            }
            _ => {}
        }
    }
    let _ = ws.close(None);
    assert!(got_scene, "no scene message; channels {channels:?}");
    for t in topics() {
        assert!(
            channels.contains_key(&t),
            "{t} not advertised: {channels:?}"
        );
    }
    let _ = child.wait();
    let r = report(&out);
    assert_eq!(r["recording"]["enabled"], false);
    assert!(!out.join(recording::FILE_NAME).exists());
}
