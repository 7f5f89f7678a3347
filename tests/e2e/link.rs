//! End-to-end: the paper's translation behind a slow link between the operator's station and
//! the vehicle, emulated on one machine in lockstep (`--delay-ms`, `--jitter-ms`, `--loss`),
//! so the outcome is deterministic. The split across machines over Zenoh is in remote.rs.

use acts_tests::*;
use serde_json::Value;

fn over_link(name: &str, link: &[&str]) -> Value {
    let out = out_dir(name);
    let config = repo().join("config/translation.toml");
    let mut args = vec![
        "--config",
        config.to_str().unwrap(),
        "--mode",
        "lockstep",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(link);
    let o = launch(&args);
    assert!(
        o.status.success(),
        "launch failed: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let r = report(&out);
    assert_eq!(r["link"]["by"], "emulated", "{}", r["link"]);
    r
}

fn missed(r: &Value) -> Vec<String> {
    r["outcome"]["marks"]
        .as_array()
        .expect("outcome.marks")
        .iter()
        .filter(|m| m["pass"] != true)
        .map(|m| m.to_string())
        .collect()
}

/// 100 ms each way (a 200 ms round trip): every mark of the translation still holds, and the
/// operator's squeeze reaches the vehicle at least a block time plus the round trip after the
/// DIB blocked it: it sees the stall 100 ms late, and its command takes 100 ms back.
#[test]
fn translation_over_a_100_ms_link_meets_every_mark() {
    let _g = lockstep();
    let r = over_link("link-100", &["--delay-ms", "100"]);
    assert_eq!(num(&r, "link.delay_ms"), 100.0);
    assert_eq!(r["outcome"]["verdict"], "pass", "missed: {:?}", missed(&r));
    let on = r["outcome"]["dib_intervals_s"][0][0]
        .as_f64()
        .expect("a DIB interval");
    let shrink = num(&r, "outcome.operator_shrink_start_s");
    // block_time 1 s (the virtual operator's), round trip 0.2 s.
    assert!(shrink >= on + 1.2, "shrink at {shrink} s, DIB from {on} s");
}

/// 500 ms each way, +-5 ms jitter, 10 % of the samples lost each way: the energy tank keeps
/// the device passive (what it put into the hand stays under its bound), the automation keeps
/// the tensions within their bounds and the UAVs off the walls, and the operator, who has
/// felt the 1 s round trip, does not take it for a block: every mark holds.
#[test]
fn translation_over_a_500_ms_lossy_link_stays_passive_and_safe() {
    let _g = lockstep();
    let r = over_link(
        "link-500",
        &["--delay-ms", "500", "--jitter-ms", "5", "--loss", "0.1"],
    );
    let injected = num(&r, "outcome.tank_injected_j");
    let bound = num(&r, "outcome.tank_bound_j");
    assert!(
        injected > 0.0 && injected <= bound,
        "{injected} J of {bound} J"
    );
    assert_eq!(num(&r, "outcome.collisions"), 0.0);
    let clearance =
        num(&r, "outcome.min_clearance_cable_m").min(num(&r, "outcome.min_clearance_uav_m"));
    assert!(clearance >= 0.3, "clearance {clearance} m");
    let (lo, hi) = (
        num(&r, "outcome.tension_min_n"),
        num(&r, "outcome.tension_max_n"),
    );
    assert!(lo >= 0.1 && hi <= 10.0, "tensions {lo}..{hi} N");
    assert_eq!(r["outcome"]["verdict"], "pass", "missed: {:?}", missed(&r));
}
