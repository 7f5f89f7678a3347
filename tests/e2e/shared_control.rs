//! End-to-end: the shared-control generator through all processes (lockstep).

use acts_tests::*;

#[test]
fn a_push_toward_a_wall_stops_short_of_it_with_clearance() {
    let _g = lockstep();
    let cfg = repo().join("config/wall.toml");
    let r = session(&cfg, "lockstep", Some(20.0), &out_dir("wall"));
    assert_eq!(r["ended"], "completed");
    let o = &r["outcome"];
    assert_eq!(num(&r, "outcome.collisions"), 0.0, "{o}");
    // Clearance of cables and UAVs >= 0.3 m (the potential's delta_min, section 5).
    for k in [
        "min_clearance_cable_m",
        "min_clearance_uav_m",
        "min_clearance_payload_m",
    ] {
        let c = num(&r, &format!("outcome.{k}"));
        assert!(c >= 0.3, "{k} = {c} m");
    }
    let tmin = num(&r, "outcome.tension_min_n");
    let tmax = num(&r, "outcome.tension_max_n");
    assert!(tmin >= 0.1 && tmax <= 10.0, "tensions [{tmin}, {tmax}] N");
    // The DIB blocked the push (Fig. 8): active for a good part of the session.
    assert!(num(&r, "outcome.dib_active_s") > 1.0, "{o}");
    // Still tracking its reference while blocked.
    assert!(
        num(&r, "outcome.payload_rms_tracking_error_m") < 0.01,
        "{o}"
    );
}

#[test]
fn a_5_n_push_toward_a_wall_0_8_m_away_keeps_the_clearance_mark() {
    let _g = lockstep();
    // config/push.toml: the hover, a wall 0.8 m from the nearest UAV, a 5 N step on the
    // payload toward it from 2 s to 12 s ([[disturbances.events]]).
    let cfg = repo().join("config/push.toml");
    let r = session(&cfg, "lockstep", Some(13.0), &out_dir("push"));
    assert_eq!(r["ended"], "completed");
    let o = &r["outcome"];
    assert_eq!(o["verdict"], "pass", "{}", o["marks"]);
    let near = num(&r, "outcome.min_clearance_uav_m").min(num(&r, "outcome.min_clearance_cable_m"));
    assert!(near >= 0.3, "clearance {near} m");
    assert_eq!(num(&r, "outcome.collisions"), 0.0, "{o}");
    // The push acted: the payload left its reference, by less than the 5 N against the
    // payload's task-space stiffness alone would hold it off (m K2 = 1.5 kg x 16 s^-2: 0.21 m).
    let dev = num(&r, "outcome.max_position_error_m");
    assert!(dev > 0.03 && dev < 5.0 / (1.5 * 16.0), "deviation {dev} m");
}
