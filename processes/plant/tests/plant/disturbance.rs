//! Disturbance schedule of section 5.2: timing, magnitudes, seeded draws.

use acts_plant::{
    DisturbanceSchedule, Event, PaperScheduleParams, PlantError, Profile, Quantity, Target,
};
use nalgebra::Vector3;
use proptest::prelude::*;

const M: usize = 8;

fn paper(seed: u64) -> DisturbanceSchedule {
    DisturbanceSchedule::paper_d1_d4(
        M,
        &PaperScheduleParams {
            seed,
            ..PaperScheduleParams::default()
        },
    )
    .unwrap()
}

fn grid(a: f64, b: f64) -> impl Iterator<Item = f64> {
    let n = ((b - a) / 0.01).round() as usize;
    (0..n).map(move |k| a + 0.01 * k as f64 + 0.005)
}

#[test]
fn phases_are_placed_with_gaps() {
    let s = paper(1);
    // Defaults: 5 s quiet start, 10 s phases, 5 s gaps.
    assert_eq!(
        s.phases(),
        &[(5.0, 15.0), (20.0, 30.0), (35.0, 45.0), (50.0, 60.0)]
    );
    assert_eq!(s.end_time(), 60.0);
    for (a, b) in [
        (0.0, 5.0),
        (15.0, 20.0),
        (30.0, 35.0),
        (45.0, 50.0),
        (60.0, 70.0),
    ] {
        for t in grid(a, b) {
            let f = s.forces_at(t);
            assert_eq!(f.payload, Vector3::zeros(), "t = {t}");
            assert!(f.uav.iter().all(|u| *u == Vector3::zeros()), "t = {t}");
        }
    }
    // Start inclusive, end exclusive.
    assert_eq!(s.forces_at(5.0).payload, Vector3::new(5.0, 0.0, 0.0));
    assert_eq!(s.forces_at(15.0).payload, Vector3::zeros());
}

#[test]
fn d1_and_d2_are_steps_along_x() {
    let s = paper(2);
    for t in grid(5.0, 15.0) {
        let f = s.forces_at(t);
        assert_eq!(f.payload, Vector3::new(5.0, 0.0, 0.0));
        assert!(f.uav.iter().all(|u| *u == Vector3::zeros()));
    }
    for t in grid(20.0, 30.0) {
        let f = s.forces_at(t);
        assert_eq!(f.payload, Vector3::new(5.0, 0.0, 0.0));
        for i in 0..16 {
            let want = if i < M {
                Vector3::new(2.0, 0.0, 0.0)
            } else {
                Vector3::zeros()
            };
            assert_eq!(f.uav[i], want, "UAV {i}");
        }
    }
}

fn peak(
    s: &DisturbanceSchedule,
    a: f64,
    b: f64,
    f: impl Fn(&acts_plant::ExternalForces) -> f64,
) -> f64 {
    grid(a, b)
        .map(|t| f(&s.forces_at(t)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn d3_and_d4_are_sinusoids_of_the_paper_amplitudes() {
    let s = paper(3);
    // D3: 2 N along X and Y on the payload only. With omega >= 0.5 rad/s a 10 s phase holds a
    // full half period, so the peaks are reached.
    assert!((peak(&s, 35.0, 45.0, |f| f.payload.x) - 2.0).abs() < 1e-3);
    assert!((peak(&s, 35.0, 45.0, |f| f.payload.y) - 2.0).abs() < 1e-3);
    assert_eq!(peak(&s, 35.0, 45.0, |f| f.payload.z), 0.0);
    assert_eq!(
        peak(&s, 35.0, 45.0, |f| f.uav.iter().map(|u| u.norm()).sum()),
        0.0
    );
    // D4: 2 N on the payload, 1 N along X and Y on every UAV.
    assert!((peak(&s, 50.0, 60.0, |f| f.payload.x) - 2.0).abs() < 1e-3);
    assert!((peak(&s, 50.0, 60.0, |f| f.payload.y) - 2.0).abs() < 1e-3);
    for i in 0..M {
        assert!((peak(&s, 50.0, 60.0, |f| f.uav[i].x) - 1.0).abs() < 1e-3);
        assert!((peak(&s, 50.0, 60.0, |f| f.uav[i].y) - 1.0).abs() < 1e-3);
        assert_eq!(peak(&s, 50.0, 60.0, |f| f.uav[i].z), 0.0);
    }
    // Sinusoids are sinusoids: the event's own formula.
    let e = s
        .events()
        .iter()
        .find(|e| e.start == 35.0 && e.amplitude.x != 0.0)
        .unwrap();
    let Profile::Sinusoid { omega, phase } = e.profile else {
        panic!("D3 must be sinusoidal")
    };
    let t = 38.25;
    assert!((s.forces_at(t).payload.x - 2.0 * (omega * (t - 35.0) + phase).sin()).abs() < 1e-12);
}

#[test]
fn draws_are_in_range_distinct_and_reproducible() {
    let s = paper(7);
    let sins: Vec<(f64, f64)> = s
        .events()
        .iter()
        .filter_map(|e| match e.profile {
            Profile::Sinusoid { omega, phase } => Some((omega, phase)),
            _ => None,
        })
        .collect();
    // D3: 2 on the payload; D4: 2 on the payload + 2 per UAV.
    assert_eq!(sins.len(), 2 + 2 + 2 * M);
    for &(w, ph) in &sins {
        assert!((0.5..=1.5).contains(&w), "omega {w}");
        assert!(
            (-core::f64::consts::PI..=core::f64::consts::PI).contains(&ph),
            "phase {ph}"
        );
    }
    // Not coordinated: every sinusoid has its own frequency.
    for i in 0..sins.len() {
        for j in 0..i {
            assert_ne!(sins[i].0, sins[j].0);
        }
    }
    assert_eq!(paper(7), s);
    assert_ne!(paper(8).events(), s.events());
    // Over many seeds the draws fill the ranges.
    let (mut wmin, mut wmax, mut pmin, mut pmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for seed in 0..200 {
        for e in paper(seed).events() {
            if let Profile::Sinusoid { omega, phase } = e.profile {
                wmin = wmin.min(omega);
                wmax = wmax.max(omega);
                pmin = pmin.min(phase);
                pmax = pmax.max(phase);
            }
        }
    }
    assert!(wmin < 0.51 && wmax > 1.49 && pmin < -3.1 && pmax > 3.1);
}

#[test]
fn custom_durations_and_single_uav_events() {
    let p = PaperScheduleParams {
        start: 1.0,
        phase_duration: 2.0,
        gap: 0.5,
        seed: 0,
        ..PaperScheduleParams::default()
    };
    let s = DisturbanceSchedule::paper_d1_d4(3, &p).unwrap();
    assert_eq!(
        s.phases(),
        &[(1.0, 3.0), (3.5, 5.5), (6.0, 8.0), (8.5, 10.5)]
    );
    let one = DisturbanceSchedule::new(
        4,
        vec![Event {
            target: Target::Uav(2),
            quantity: Quantity::Force,
            profile: Profile::Step,
            amplitude: Vector3::new(0.0, 0.0, -1.0),
            start: 0.0,
            end: 1.0,
        }],
    )
    .unwrap();
    let f = one.forces_at(0.5);
    assert_eq!(f.uav[2], Vector3::new(0.0, 0.0, -1.0));
    assert_eq!(f.uav[1], Vector3::zeros());
    assert_eq!(f.payload, Vector3::zeros());
}

#[test]
fn invalid_events_are_rejected_with_the_field() {
    let ev = |target, start, end| Event {
        target,
        quantity: Quantity::Force,
        profile: Profile::Step,
        amplitude: Vector3::x(),
        start,
        end,
    };
    let e = DisturbanceSchedule::new(4, vec![ev(Target::Uav(4), 0.0, 1.0)]).unwrap_err();
    assert!(matches!(
        e,
        PlantError::IndexOutOfRange {
            index: 4,
            count: 4,
            ..
        }
    ));
    let e = DisturbanceSchedule::new(
        4,
        vec![ev(Target::Payload, 0.0, 1.0), ev(Target::Payload, 2.0, 1.0)],
    )
    .unwrap_err();
    assert!(e.to_string().contains("disturbance.events[1].end"), "{e}");
    let e = DisturbanceSchedule::paper_d1_d4(
        4,
        &PaperScheduleParams {
            phase_duration: 0.0,
            ..PaperScheduleParams::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("disturbance.phase_duration"), "{e}");
    assert!(DisturbanceSchedule::empty(17).is_err());
}

proptest! {
    /// At any time: no vertical force, payload |F_x|, |F_y| <= 5 N and UAV components <= 2 N.
    #[test]
    fn forces_are_bounded(seed in 0u64..1000, t in -5.0f64..80.0) {
        let f = paper(seed).forces_at(t);
        prop_assert_eq!(f.payload.z, 0.0);
        prop_assert!(f.payload.x.abs() <= 5.0 && f.payload.y.abs() <= 2.0);
        for u in &f.uav {
            prop_assert_eq!(u.z, 0.0);
            prop_assert!(u.x.abs() <= 2.0 && u.y.abs() <= 1.0);
        }
    }
}

fn one(quantity: Quantity, profile: Profile, target: Target) -> DisturbanceSchedule {
    DisturbanceSchedule::new(
        4,
        vec![Event {
            target,
            quantity,
            profile,
            amplitude: Vector3::new(0.0, 4.0, 0.0),
            start: 2.0,
            end: 6.0,
        }],
    )
    .unwrap()
}

#[test]
fn a_ramp_rises_linearly_then_holds() {
    let s = one(
        Quantity::Force,
        Profile::Ramp { rise: 2.0 },
        Target::Payload,
    );
    assert_eq!(s.forces_at(1.99).payload, Vector3::zeros());
    assert!((s.forces_at(3.0).payload.y - 2.0).abs() < 1e-12);
    assert!((s.forces_at(4.5).payload.y - 4.0).abs() < 1e-12);
    assert_eq!(s.forces_at(6.0).payload, Vector3::zeros());
}

#[test]
fn a_gust_is_zero_at_its_ends_and_full_at_mid_event() {
    let s = one(Quantity::Force, Profile::Gust, Target::Uav(1));
    assert!(s.forces_at(2.0).uav[1].norm() < 1e-12);
    assert!((s.forces_at(4.0).uav[1].y - 4.0).abs() < 1e-12);
    assert!(s.forces_at(5.999).uav[1].norm() < 1e-4);
    // Smooth: a quarter of the way it is at half strength.
    assert!((s.forces_at(3.0).uav[1].y - 2.0).abs() < 1e-12);
    assert_eq!(s.forces_at(4.0).uav[0], Vector3::zeros());
}

#[test]
fn a_torque_event_is_a_torque_and_not_a_force() {
    let s = one(Quantity::Torque, Profile::Step, Target::AllUavs);
    let f = s.forces_at(3.0);
    assert_eq!(f.payload, Vector3::zeros());
    assert_eq!(f.uav[0], Vector3::zeros());
    for i in 0..4 {
        assert_eq!(f.uav_torque[i], Vector3::new(0.0, 4.0, 0.0));
    }
    assert_eq!(f.uav_torque[4], Vector3::zeros(), "only the m UAVs");
    let p = one(Quantity::Torque, Profile::Step, Target::Payload).forces_at(3.0);
    assert_eq!(p.payload_torque, Vector3::new(0.0, 4.0, 0.0));
}

#[test]
fn a_ramp_without_a_rise_time_is_refused() {
    let e = DisturbanceSchedule::new(
        4,
        vec![Event {
            target: Target::Payload,
            quantity: Quantity::Force,
            profile: Profile::Ramp { rise: 0.0 },
            amplitude: Vector3::x(),
            start: 0.0,
            end: 1.0,
        }],
    )
    .unwrap_err();
    assert!(e.to_string().contains("rise"), "{e}");
}
