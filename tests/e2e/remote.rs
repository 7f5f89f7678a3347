//! End-to-end: a session split across two sides that share no shared memory (two iceoryx2
//! prefixes, as on two machines), joined only by their bridges over Zenoh on loopback.

use acts_tests::*;

/// A realtime hover, the operator's station on one side and the vehicle on the other: the
/// station's scripted command (0.1 m/s along x for 1.5 s) crosses the link and moves the
/// payload 0.15 m into its goal box, the plant states come back and close the haptic loop's
/// chain, and the vehicle's report carries the link's round trip.
#[test]
fn a_station_and_a_vehicle_over_zenoh_fly_one_session() {
    let _g = serial();
    let cfg = config_variant("hover.toml", "remote_hover", |c| {
        c.duration_s = 4.0;
        c.haptic.driver = acts_config::HapticDriver::Script;
        c.haptic.script = vec![
            acts_config::ScriptStep {
                t: 0.5,
                velocity: [0.1, 0.0, 0.0],
                ..Default::default()
            },
            acts_config::ScriptStep {
                t: 2.0,
                ..Default::default()
            },
        ];
        c.goal.position = Some([0.15, 0.0, 4.0]);
        c.goal.half_extents = [0.04, 0.04, 0.04];
        c.marks.goal_reached = true;
    });
    let cfg = cfg.to_str().unwrap();
    // Built before either side starts: two launchers building at once would start the sides
    // minutes apart (the second waits on cargo's lock), and the vehicle does not wait.
    assert!(launch(&["--help"]).status.success());
    let port = 17_000 + std::process::id() % 1000;
    let (listen, connect) = (
        format!("tcp/127.0.0.1:{port}"),
        format!("tcp/127.0.0.1:{port}"),
    );
    let (vout, sout) = (out_dir("remote-vehicle"), out_dir("remote-station"));
    let common = [
        "--config", cfg, "--mode", "realtime", "--quiet", "--link", "e2e",
    ];
    let sv = format!("rv{}", std::process::id());
    let ss = format!("rs{}", std::process::id());
    let mut vehicle = spawn_launch(
        &[
            &common[..],
            &["--role", "vehicle", "--session", &sv, "--listen", &listen],
        ]
        .concat(),
        &vout,
        true,
    );
    let station = spawn_launch(
        &[
            &common[..],
            &["--role", "station", "--session", &ss, "--connect", &connect],
        ]
        .concat(),
        &sout,
        true,
    )
    .wait_with_output()
    .unwrap();
    let v = vehicle.wait().unwrap();
    assert!(
        station.status.success() && v.success(),
        "station: {}\n{}",
        station.status,
        String::from_utf8_lossy(&station.stderr)
    );
    let r = report(&vout);
    assert_eq!(r["ended"], "completed");
    assert_eq!(r["outcome"]["verdict"], "pass", "{}", r["outcome"]);
    assert_eq!(r["outcome"]["goal_reached"], true);
    // The feedback came back: the haptic loop measured its chain through the link.
    assert!(
        num(&r, "chain_latency_samples") > 1000.0,
        "{}",
        r["chain_latency_us"]
    );
    assert!(num(&r, "network.rtt_ms.count") > 1000.0, "{}", r["network"]);
    assert_eq!(num(&r, "network.refused"), 0.0);
    // The station's own view of the link.
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sout.join("network-station.json")).unwrap())
            .unwrap();
    assert!(st["received"].as_u64().unwrap() > 1000, "{st}");
    // Each side cleaned up its own shared memory, and only that.
    assert!(leftovers(&sv).is_empty() && leftovers(&ss).is_empty());
}
