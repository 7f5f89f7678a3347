//! Prints what each cable did in a time window of a recording: true tension, requested
//! tension, the UAV anchor's error to chi_ref along the cable (m, + = too far out) and the
//! cable's elevation/azimuth reference rate. For debugging tension transients.
//!   cargo run --release -p acts-report --example window -- DIR/session.mcap T0 T1 [EVERY_MS]
use acts_recording::{self as recording, Item};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&a[1]).expect("recording");
    let (t0, t1): (f64, f64) = (a[2].parse().unwrap(), a[3].parse().unwrap());
    let every: u64 = a.get(4).map(|s| s.parse().unwrap()).unwrap_or(10);
    let mut tref: BTreeMap<u64, [f64; 16]> = BTreeMap::new();
    let mut refs: BTreeMap<u64, [[f64; 3]; 16]> = BTreeMap::new();
    let mut states = Vec::new();
    recording::read(&bytes, |it| match it {
        Item::Actuation(h, x) => {
            tref.insert(h.tick, x.tension_ref);
        }
        Item::Reference(h, r) => {
            refs.insert(h.tick, r.anchor);
        }
        Item::Command(h, c)
            if std::env::var_os("ACTS_COMMANDS").is_some()
                && (h.tick as f64) * 1e-3 >= t0
                && (h.tick as f64) * 1e-3 <= t1
                && h.tick % every == 0 =>
        {
            println!(
                "cmd tick {} mode {} buttons {} v {:?} rpy_rate {:?} elev {} force {:?}",
                h.tick,
                c.mode,
                c.buttons,
                c.velocity,
                c.rpy_rate,
                c.elevation_rate,
                c.feedback_force
            );
        }
        Item::State(h, s) if s.time_s >= t0 && s.time_s <= t1 && h.tick % every == 0 => {
            states.push((h.tick, *s));
        }
        _ => {}
    });
    for (tick, s) in states {
        let m = (s.count as usize).min(acts_shm_types::MAX_UAVS);
        let t = &s.truth;
        let q = t.payload_orientation;
        let r = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
        let p = Vector3::from(t.payload_position);
        print!("t={:.3} rot={:.3}deg", s.time_s, r.angle().to_degrees());
        // The actuation of tick k-1 acted during step k.
        let req = tref
            .get(&(tick.saturating_sub(1)))
            .copied()
            .unwrap_or([0.0; 16]);
        let anchors = refs.get(&tick).copied().unwrap_or([[0.0; 3]; 16]);
        for i in 0..m {
            let qa = t.uav_orientation[i];
            let ra = UnitQuaternion::from_quaternion(Quaternion::new(qa[0], qa[1], qa[2], qa[3]));
            let anchor = Vector3::from(t.uav_position[i]) + ra * Vector3::new(0.0, 0.0, -0.05);
            let n = (anchor - p).normalize();
            let e = (anchor - Vector3::from(anchors[i])).dot(&n);
            print!(" | {i}: {:5.2}/{:5.2} {:+.3}", t.tension[i], req[i], e);
        }
        println!();
    }
}
