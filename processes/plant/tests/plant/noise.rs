//! Sensor noise: sample standard deviations within 10% of the sigmas, zero mean, seeded.

use crate::common;

use acts_plant::{Actuation, ExternalForces, Plant, PlantParams, SensorParams};
use nalgebra::Vector3;

const N: usize = 20_000;

fn rig(seed: u64) -> Plant {
    let mut p: PlantParams = common::params();
    p.sensor = SensorParams {
        seed,
        ..SensorParams::default()
    };
    let init = common::symmetric_init(&p);
    let mut plant = common::pinned_rig(p, &init);
    // Load the cables (~2.9 N, far above the tension sigma so the clamp at 0 stays inactive).
    for _ in 0..500 {
        plant
            .step(&Actuation::default(), &ExternalForces::zero())
            .unwrap();
    }
    plant
}

struct Stat {
    n: f64,
    sum: f64,
    sq: f64,
}

impl Stat {
    fn new() -> Self {
        Self {
            n: 0.0,
            sum: 0.0,
            sq: 0.0,
        }
    }
    fn add(&mut self, x: f64) {
        self.n += 1.0;
        self.sum += x;
        self.sq += x * x;
    }
    fn check(&self, sigma: f64, what: &str) {
        let mean = self.sum / self.n;
        let sd = (self.sq / self.n - mean * mean).sqrt();
        assert!(
            (sd - sigma).abs() < 0.1 * sigma,
            "{what}: sd {sd:.4e} vs sigma {sigma:.4e}"
        );
        assert!(
            mean.abs() < 5.0 * sigma / self.n.sqrt(),
            "{what}: mean {mean:.3e}"
        );
    }
}

#[test]
fn sample_deviations_match_sigmas() {
    let mut plant = rig(5);
    let truth = *plant.state();
    let sig = plant.params().sensor;
    assert!((sig.orientation - 0.02f64.to_radians()).abs() < 1e-15);
    let mut st: Vec<Stat> = (0..8).map(|_| Stat::new()).collect();
    for _ in 0..N {
        let m = plant.measure();
        let dp = m.payload.position - truth.payload.position;
        let dv = m.payload.velocity - truth.payload.velocity;
        let dr = (m.payload.orientation * truth.payload.orientation.inverse()).scaled_axis();
        let dw = m.payload.angular_velocity - truth.payload.angular_velocity;
        let du = m.uav[2].position - truth.uav[2].position;
        let dwu = m.uav[2].angular_velocity - truth.uav[2].angular_velocity;
        let dru = (m.uav[2].orientation * truth.uav[2].orientation.inverse()).scaled_axis();
        let dt = m.cable[4].tension - truth.cable[4].tension;
        for k in 0..3 {
            st[0].add(dp[k]);
            st[1].add(dv[k]);
            st[2].add(dr[k]);
            st[3].add(dw[k]);
            st[4].add(du[k]);
            st[5].add(dwu[k]);
            st[6].add(dru[k]);
        }
        st[7].add(dt);
        // Rotation matrix and quaternion agree; geometry recomputed from the noisy poses.
        let rq = m.payload.orientation.to_rotation_matrix().into_inner();
        assert!((rq - m.payload.rotation).norm() < 1e-12);
        let a = m.uav[2].position + m.uav[2].orientation * plant.params().uav.anchor_offset;
        assert!((a - m.uav[2].anchor).norm() < 1e-12);
        assert!(
            (m.cable[2].distance - (m.uav[2].anchor - m.cable[2].attachment).norm()).abs() < 1e-12
        );
    }
    st[0].check(sig.position, "payload position");
    st[1].check(sig.velocity, "payload velocity");
    st[2].check(sig.orientation, "payload orientation");
    st[3].check(sig.angular_velocity, "payload angular velocity");
    st[4].check(sig.position, "UAV position");
    st[5].check(sig.angular_velocity, "UAV angular velocity");
    st[6].check(sig.orientation, "UAV orientation");
    st[7].check(sig.tension, "tension");
    // Measuring does not touch the truth.
    assert_eq!(*plant.state(), truth);
}

#[test]
fn noise_is_reproducible_for_the_seed() {
    let (mut a, mut b, mut c) = (rig(9), rig(9), rig(10));
    for _ in 0..100 {
        let (ma, mb, mc) = (a.measure(), b.measure(), c.measure());
        assert_eq!(ma, mb);
        assert_ne!(ma.payload.position, mc.payload.position);
    }
}

#[test]
fn slack_tension_reads_non_negative() {
    let mut p = common::params();
    p.sensor = SensorParams {
        seed: 3,
        ..SensorParams::default()
    };
    p.cables.truncate(1);
    let mut init = acts_plant::InitialState {
        payload_position: Vector3::new(0.0, 0.0, 1.5),
        ..acts_plant::InitialState::default()
    };
    init.uav[0].position = Vector3::new(0.3, 0.0, 2.0);
    let mut plant = Plant::new(p, &init).unwrap();
    plant.set_payload_pinned(true);
    plant.set_uav_pinned(0, true).unwrap();
    plant
        .step(&Actuation::default(), &ExternalForces::zero())
        .unwrap();
    assert_eq!(plant.state().cable[0].tension, 0.0);
    let mut zeros = 0;
    for _ in 0..1000 {
        let m = plant.measure();
        assert!(m.cable[0].tension >= 0.0);
        assert!(m.cable[0].slack);
        if m.cable[0].tension == 0.0 {
            zeros += 1;
        }
    }
    assert!(zeros > 400 && zeros < 600, "{zeros}");
}
