//! End-to-end: the paper's experiments of section 5.1 through all processes, lockstep, with the
//! virtual operator, held to their marks (each config's [marks]; the disturbances of 5.2 are in
//! closed_loop.rs). Full scenarios: translation 100 s, rotation 30 s of simulated time.

use acts_tests::*;
use serde_json::Value;

/// Panics with every missed mark unless the monitor's verdict is "pass".
fn assert_passes(r: &Value) {
    let o = &r["outcome"];
    let missed: Vec<&Value> = o["marks"]
        .as_array()
        .expect("outcome.marks")
        .iter()
        .filter(|m| m["pass"] != true)
        .collect();
    assert!(
        !o["marks"].as_array().unwrap().is_empty(),
        "no marks judged"
    );
    assert_eq!(o["verdict"], "pass", "missed: {missed:?}\noutcome: {o}");
}

/// The DIB's first interval (s).
fn first_dib(r: &Value) -> (f64, f64) {
    let i = &r["outcome"]["dib_intervals_s"][0];
    (i[0].as_f64().unwrap(), i[1].as_f64().unwrap())
}

#[test]
fn translation_is_blocked_at_the_passage_squeezes_through_and_reaches_the_goal() {
    let _g = lockstep();
    let r = session(
        &repo().join("config/translation.toml"),
        "lockstep",
        None,
        &out_dir("translation"),
    );
    // Goal, clearance >= 0.3 m, tensions in [0.1, 10] N, orientation error < 0.3 deg, no
    // collision, DIB active, and the squeeze released it.
    assert_passes(&r);
    let o = &r["outcome"];
    // Blocked at the entry: the walls start at x = 4 m, 11 m from the start; the formation
    // (1.8 m wide) reaches their 1 m potential band after ~8 m, i.e. > 20 s at 0.4 m/s.
    let (on, off) = first_dib(&r);
    assert!((20.0..35.0).contains(&on), "DIB from {on} s");
    // The operator felt the block as a force against its push (Fig. 13a) and only then
    // squeezed: its reaction (block_time 1 s + what it sees late) follows the block.
    assert!(
        num(&r, "outcome.feedback_along_push_during_dib_n") < -0.5,
        "{o}"
    );
    let shrink = num(&r, "outcome.operator_shrink_start_s");
    assert!(
        shrink > on + 1.0 && shrink < off,
        "shrink at {shrink} s, DIB {on}..{off} s"
    );
    // It opened the formation again as long as it squeezed it.
    assert!(
        (num(&r, "outcome.operator_open_s") - num(&r, "outcome.operator_shrink_s")).abs() < 0.01,
        "{o}"
    );
    // Over the beam the payload was pushed up but kept clear of it (beam top 0.9 m below).
    let payload = num(&r, "outcome.min_clearance_payload_m");
    assert!(
        (0.5..1.0).contains(&payload),
        "payload clearance {payload} m"
    );
}

#[test]
fn rotation_is_blocked_by_the_columns_squeezes_and_reaches_the_goal_orientation() {
    let _g = lockstep();
    let r = session(
        &repo().join("config/rotation.toml"),
        "lockstep",
        None,
        &out_dir("rotation"),
    );
    // Goal orientation within 1 deg, clearance >= 0.3 m, tensions in bounds, DIB active.
    assert_passes(&r);
    // The columns stop the open formation's yaw early (the paper: 3-5 s), and the squeeze
    // frees it.
    let (on, off) = first_dib(&r);
    assert!(on < 8.0 && off > on, "DIB {on}..{off} s");
    let shrink = num(&r, "outcome.operator_shrink_start_s");
    assert!(
        shrink > on && shrink < off,
        "shrink at {shrink} s, DIB {on}..{off} s"
    );
    // The position is held while it turns.
    assert!(
        num(&r, "outcome.max_position_error_m") < 0.02,
        "{}",
        r["outcome"]
    );
}

/// A scene nobody tuned: the rotation with 12 cables (a formation from `acts-formation
/// make`), four columns 2.65 m out midway between UAVs. The open formation starts 0.36 m
/// from them, inside the potential's range, so the avoidance turns the near cables from the
/// first cycle on while the yaw begins. Its cables stay within the tension bounds because the
/// obstacle rates ramp in from rest (unramped, a cable went slack and then took 44-166 N).
#[test]
fn a_12_cable_rotation_among_columns_keeps_its_tensions_within_bounds() {
    let _g = lockstep();
    let cfg = config_variant("rotation.toml", "rotation_12", |c| {
        let (made, _) = acts_formation::make(c, 12, 2.0, 40.0).expect("a 12-cable formation");
        made.apply_to(c);
        c.obstacles = (0..4)
            .map(|k| {
                let az = (15.0 + 90.0 * k as f64).to_radians();
                let (x, y) = (2.65 * az.cos(), 2.65 * az.sin());
                acts_config::Obstacle::Capsule {
                    a: [x, y, 0.0],
                    b: [x, y, 8.0],
                    radius: 0.25,
                }
            })
            .collect();
        // The goal, the clearance, the tensions, no collision; no particular DIB episode.
        c.marks.dib_active = false;
    });
    let r = session(&cfg, "lockstep", None, &out_dir("rotation_12"));
    assert_passes(&r);
    let (lo, hi) = (
        num(&r, "outcome.tension_min_n"),
        num(&r, "outcome.tension_max_n"),
    );
    assert!(lo >= 0.1 && hi <= 10.0, "tensions {lo} .. {hi} N");
    assert!(
        num(&r, "outcome.min_clearance_uav_m") >= 0.3,
        "{}",
        r["outcome"]
    );
}

/// A scene nobody tuned (config/low-ceiling.toml): a slab 1.6 m over the payload's route.
/// The open formation's UAVs would meet it; the operator's plan says the way is lower there,
/// so it opens the formation before the slab (13 deg at 0.1 rad/s: 2.3 s), flies under it and
/// restores the formation past it.
#[test]
fn under_a_low_ceiling_the_operator_opens_ahead_and_reaches_the_goal() {
    let _g = lockstep();
    let r = session(
        &repo().join("config/low-ceiling.toml"),
        "lockstep",
        None,
        &out_dir("low-ceiling"),
    );
    // Goal, clearance >= 0.3 m, tensions in [0.1, 10] N, no collision.
    assert_passes(&r);
    let o = &r["outcome"];
    let (open, shrink) = (
        num(&r, "outcome.operator_open_start_s"),
        num(&r, "outcome.operator_shrink_start_s"),
    );
    assert!(open < shrink, "opened at {open} s, restored at {shrink} s");
    assert!(num(&r, "outcome.operator_open_s") > 2.2, "{o}");
    assert!(
        (num(&r, "outcome.operator_open_s") - num(&r, "outcome.operator_shrink_s")).abs() < 0.01,
        "{o}"
    );
    // Opened ahead: nothing ever blocked the push.
    assert_eq!(num(&r, "outcome.dib_active_s"), 0.0, "{o}");
}

/// A scene nobody tuned (config/pole-forest.toml): 28 poles on a jittered 3.5 m grid, the
/// open formation fits between no two of them. The operator plans a route between the poles
/// and squeezes the formation when it is blocked or sees a cable dragged around a pole; the
/// goal is reached with every cable taut and unsnapped and the clearance kept.
#[test]
fn through_a_pole_forest_the_planned_route_reaches_the_goal() {
    let _g = lockstep();
    let r = session(
        &repo().join("config/pole-forest.toml"),
        "lockstep",
        None,
        &out_dir("pole-forest"),
    );
    assert_passes(&r);
    let (lo, hi) = (
        num(&r, "outcome.tension_min_n"),
        num(&r, "outcome.tension_max_n"),
    );
    assert!(lo >= 0.1 && hi <= 10.0, "tensions {lo} .. {hi} N");
    assert!(
        num(&r, "outcome.min_clearance_uav_m") >= 0.3,
        "{}",
        r["outcome"]
    );
    assert!(
        num(&r, "outcome.operator_shrink_s") > 0.0,
        "{}",
        r["outcome"]
    );
}

/// A scene the operator's map is wrong about (config/closed-door.toml): the doorway on the
/// straight line is closed and the map does not show it. Stopped at the door, squeezing to no
/// avail, the operator backs off and plans another way through the side doorway; the goal is
/// reached only that way (the straight one is solid), with every mark kept.
#[test]
fn stuck_at_a_closed_door_the_operator_backs_off_and_goes_round_by_the_other_doorway() {
    let _g = lockstep();
    let r = session(
        &repo().join("config/closed-door.toml"),
        "lockstep",
        None,
        &out_dir("closed-door"),
    );
    assert_passes(&r);
    // Blocked at the door, it squeezed before it gave up on that way.
    assert!(
        num(&r, "outcome.operator_shrink_s") > 0.0,
        "{}",
        r["outcome"]
    );
    let (lo, hi) = (
        num(&r, "outcome.tension_min_n"),
        num(&r, "outcome.tension_max_n"),
    );
    assert!(lo >= 0.1 && hi <= 10.0, "tensions {lo} .. {hi} N");
}

/// Lockstep translation with the generator crashing at 50 s, on the cruise between the beam
/// and the goal (config `[[inject]]` kind `crash`: an abort, at the same tick every run): the
/// launcher restarts it, the chain hands it the samples it waits on (service history), it
/// rejoins from the measured motion, and the scenario still meets every mark.
#[test]
fn translation_meets_its_marks_with_the_generator_crashed_and_restarted_in_lockstep() {
    // Beside another lockstep session as well: the restarted generator's first cycle waits for
    // every input the stopped chain hands it, so the order of those hand-overs (a busy CPU's)
    // changes nothing.
    let _g = lockstep();
    let cfg = config_variant("translation.toml", "translation_crash", |c| {
        c.inject.push(acts_config::Inject {
            process: "generator".into(),
            kind: acts_config::InjectKind::Crash,
            at_s: 50.0,
            for_s: None,
        });
    });
    let session = format!("crashgen{}", std::process::id());
    let out = out_dir("translation_crashed_generator");
    let child = spawn_launch(
        &[
            "--config",
            cfg.to_str().expect("repo path is UTF-8"),
            "--mode",
            "lockstep",
            "--session",
            &session,
            "--quiet",
        ],
        &out,
        true,
    );
    let o = child.wait_with_output().expect("launcher");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "launcher failed: {stderr}");
    assert!(
        stderr.contains("`generator` died") && stderr.contains("restarting"),
        "no restart in: {stderr}"
    );
    let log = std::fs::read_to_string(out.join("logs/generator.log")).unwrap_or_default();
    assert!(
        log.contains("rejoined the session at the controller's reference"),
        "generator log: {log}"
    );
    let r = report(&out);
    assert_eq!(r["ended"], "completed");
    // The rejoined generator never ran short of an input, so the controller never held.
    for p in ["generator", "controller"] {
        assert_eq!(
            r["processes"][p]["stale_cycles"].as_u64(),
            Some(0),
            "{p}: {}",
            r["processes"][p]
        );
    }
    assert_eq!(r["faults"]["restarts"].as_array().map(Vec::len), Some(1));
    assert_passes(&r);
    assert!(leftovers(&session).is_empty());
}
