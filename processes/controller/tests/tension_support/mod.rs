//! Random cable configurations for the tension-distribution tests and benchmark (seeded).
//!
//! Payload box 0.6 x 0.6 x 0.2 m centred at its CoM, cable elevations 20-70 deg, wrenches around
//! gravity compensation of the 1.5 kg payload, world frame, N and N m.

#![allow(dead_code)]

use acts_controller::tension::WrenchMatrix;
use nalgebra::{Vector3, Vector6};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub const G: f64 = 9.81;
pub const PAYLOAD_MASS: f64 = 1.5;
pub const HALF_BOX: [f64; 3] = [0.3, 0.3, 0.1];

/// A random point on the surface of the payload box (faces weighted by area).
pub fn point_on_box(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let h = HALF_BOX;
    let areas = [h[1] * h[2], h[0] * h[2], h[0] * h[1]];
    let total: f64 = areas.iter().sum();
    let mut pick = rng.random::<f64>() * total;
    let mut axis = 2;
    for (k, a) in areas.iter().enumerate() {
        if pick < *a {
            axis = k;
            break;
        }
        pick -= a;
    }
    let mut p = Vector3::from_fn(|k, _| rng.random_range(-h[k]..h[k]));
    p[axis] = if rng.random::<bool>() {
        h[axis]
    } else {
        -h[axis]
    };
    p
}

/// Eq. 21 for `m` cables: elevations 20-70 deg; azimuths spread around the circle with jitter
/// (or, with `spread = false`, uniform at random); attachment points on the box surface.
pub fn random_wrench_matrix(rng: &mut ChaCha8Rng, m: usize, spread: bool) -> WrenchMatrix {
    let mut a = WrenchMatrix::zeros();
    let sector = std::f64::consts::TAU / m as f64;
    for i in 0..m {
        let elevation = rng.random_range(20f64..70.0).to_radians();
        let azimuth = if spread {
            i as f64 * sector + rng.random_range(-0.4..0.4) * sector
        } else {
            rng.random_range(0.0..std::f64::consts::TAU)
        };
        let n = Vector3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        );
        let b = point_on_box(rng);
        a.fixed_view_mut::<3, 1>(0, i).copy_from(&n);
        a.fixed_view_mut::<3, 1>(3, i).copy_from(&b.cross(&n));
    }
    a
}

/// Gravity compensation `[0, 0, m g, 0, 0, 0]` plus a perturbation of up to `scale` x (4 N, 0.6 N m)
/// per axis.
pub fn random_wrench(rng: &mut ChaCha8Rng, scale: f64) -> Vector6<f64> {
    let mut w = Vector6::new(0.0, 0.0, PAYLOAD_MASS * G, 0.0, 0.0, 0.0);
    for k in 0..6 {
        let amp = if k < 3 { 4.0 } else { 0.6 };
        w[k] += scale * amp * rng.random_range(-1.0..1.0);
    }
    w
}

/// A problem mix with feasible and infeasible cases: 80 % spread azimuths; perturbation scale
/// uniform in [0, 0.5] (70 %), [0.5, 1.5] (20 %) or [1.5, 6] (10 %).
pub fn random_problem(rng: &mut ChaCha8Rng, m: usize) -> (WrenchMatrix, Vector6<f64>) {
    let spread = rng.random::<f64>() < 0.8;
    let a = random_wrench_matrix(rng, m, spread);
    let u = rng.random::<f64>();
    let scale = if u < 0.7 {
        rng.random_range(0.0..0.5)
    } else if u < 0.9 {
        rng.random_range(0.5..1.5)
    } else {
        rng.random_range(1.5..6.0)
    };
    (a, random_wrench(rng, scale))
}
