//! Free pendulum: payload on one cable from a held anchor.

use crate::common;

use acts_plant::{Actuation, CableParams, ExternalForces, InitialState, Plant, PlantParams};
use nalgebra::{UnitQuaternion, Vector3};

const ANCHOR: Vector3<f64> = Vector3::new(0.0, 0.0, 3.0);

/// One cable of length `len` attached at `P_b = (0, 0, d)`; rope angle `theta1` from the
/// vertical, payload tilted so that its CoM is at angle `theta2` below the attachment, both in
/// the x-z plane, at rest; the anchor is held.
fn pendulum(len: f64, d: f64, theta1: f64, theta2: f64) -> (Plant, PlantParams) {
    let mut p = common::params();
    p.cables = vec![CableParams {
        attachment: Vector3::new(0.0, 0.0, d),
        length: len,
    }];
    let b = ANCHOR + len * Vector3::new(theta1.sin(), 0.0, -theta1.cos());
    // CoM - B = d (sin theta2, 0, -cos theta2) = R_y(-theta2) (0, 0, -d).
    let mut init = InitialState {
        payload_orientation: UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -theta2),
        payload_position: b + d * Vector3::new(theta2.sin(), 0.0, -theta2.cos()),
        ..InitialState::default()
    };
    init.uav[0].position = ANCHOR - p.uav.anchor_offset;
    (common::pinned_rig(p.clone(), &init), p)
}

/// Times of upward zero crossings of x (linear interpolation) over `steps` steps.
fn crossings(plant: &mut Plant, steps: usize, mut x_of: impl FnMut(&Plant) -> f64) -> Vec<f64> {
    let (a, e) = (Actuation::default(), ExternalForces::zero());
    let dt = plant.params().solver.dt;
    let mut out = Vec::new();
    let mut x_prev = x_of(plant);
    for _ in 0..steps {
        plant.step(&a, &e).unwrap();
        let x = x_of(plant);
        if x_prev < 0.0 && x >= 0.0 {
            let t = plant.time() - dt + dt * (-x_prev) / (x - x_prev);
            out.push(t);
        }
        x_prev = x;
    }
    out
}

fn mean_period(c: &[f64]) -> f64 {
    (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64
}

/// Attachment at the payload's centre of mass: the box does not rotate and the system is a
/// simple pendulum of length L. Period 2 pi sqrt(L/g) (1 + theta0^2/16) within 0.1%; the
/// swing energy drifts by less than 0.1% over 20 periods.
#[test]
fn simple_pendulum_period_and_energy() {
    let (len, theta0) = (1.0, 5f64.to_radians());
    let (mut plant, p) = pendulum(len, 0.0, theta0, 0.0);
    let g = p.solver.gravity;
    let t_theory = 2.0 * core::f64::consts::PI * (len / g).sqrt() * (1.0 + theta0 * theta0 / 16.0);
    // Swing energy relative to rest at the bottom.
    let z_bottom = ANCHOR.z - len;
    let mass = p.payload.mass;
    let swing = |pl: &Plant| pl.mechanical_energy() - mass * g * z_bottom;
    let e_start = swing(&plant);
    assert!((e_start - mass * g * len * (1.0 - theta0.cos())).abs() < 1e-9);
    let (a, ext) = (Actuation::default(), ExternalForces::zero());
    let dt = p.solver.dt;
    // The rope starts unstretched and settles to its static stretch (~25 um here) within a few
    // ms: m g * stretch (~0.7% of this small swing) leaves the swing once. Reference the drift
    // to the energy after 0.1 s.
    for _ in 0..100 {
        plant.step(&a, &ext).unwrap();
    }
    let e0 = swing(&plant);
    assert!(((e0 - e_start) / e_start).abs() < 0.01);
    let steps = (21.5 * t_theory / dt) as usize;
    let mut ups = Vec::new();
    let mut x_prev = plant.state().payload.position.x;
    let mut max_drift: f64 = 0.0;
    let mut last_drift = 0.0;
    for _ in 0..steps {
        plant.step(&a, &ext).unwrap();
        let x = plant.state().payload.position.x;
        if x_prev < 0.0 && x >= 0.0 {
            ups.push(plant.time() - dt + dt * (-x_prev) / (x - x_prev));
        }
        x_prev = x;
        last_drift = (swing(&plant) - e0) / e0;
        max_drift = max_drift.max(last_drift.abs());
    }
    let period = mean_period(&ups);
    let rel = (period - t_theory) / t_theory;
    println!(
        "simple pendulum: period {period:.6} s, theory {t_theory:.6} s, rel {rel:.2e}, max energy drift {max_drift:.2e}, final {last_drift:.2e} over {} periods",
        ups.len() - 1
    );
    assert!(ups.len() >= 20);
    assert!(rel.abs() < 1e-3, "period {period} vs {t_theory}");
    assert!(max_drift < 1e-3, "energy drift {max_drift}");
    // The box did not start rotating.
    assert!(plant.state().payload.angular_velocity.norm() < 1e-6);
}

/// Attachment 0.1 m above the CoM: rope + box form a double pendulum (the box turns about B).
/// Started in the slow normal mode of the linearised system, the period matches that mode
/// within 1% (and differs from the simple pendulum of length L + d and from the rigid
/// physical pendulum by more than that).
#[test]
fn offset_attachment_swings_in_the_physical_pendulum_mode() {
    let (len, d) = (1.0, 0.1);
    let p0 = PlantParams::default();
    let (mass, g) = (p0.payload.mass, p0.solver.gravity);
    let inertia = p0.payload.principal_inertia().y;
    // Linearised Lagrangian: M q'' + K q = 0, q = (theta1, theta2).
    let (a, b, c) = (mass * len * len, mass * len * d, mass * d * d + inertia);
    let (k1, k2) = (mass * g * len, mass * g * d);
    let qa = a * c - b * b;
    let qb = -(k1 * c + k2 * a);
    let qc = k1 * k2;
    let lambda = (-qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    let ratio = (k1 - lambda * a) / (lambda * b);
    let t_mode = 2.0 * core::f64::consts::PI / lambda.sqrt();
    let t_simple = 2.0 * core::f64::consts::PI * ((len + d) / g).sqrt();
    let t_rigid = 2.0
        * core::f64::consts::PI
        * ((mass * (len + d).powi(2) + inertia) / (mass * g * (len + d))).sqrt();
    assert!((t_mode - t_simple).abs() / t_mode > 0.01);
    assert!((t_mode - t_rigid).abs() / t_mode > 0.003);

    let theta1 = 2f64.to_radians();
    let (mut plant, p) = pendulum(len, d, theta1, ratio * theta1);
    let steps = (15.5 * t_mode / p.solver.dt) as usize;
    let ups = crossings(&mut plant, steps, |pl| pl.state().payload.position.x);
    let period = mean_period(&ups);
    let rel = (period - t_mode) / t_mode;
    println!(
        "double pendulum: slow mode {t_mode:.5} s (ratio {ratio:.3}), measured {period:.5} s, rel {rel:.2e}; simple {t_simple:.5} s, rigid {t_rigid:.5} s"
    );
    assert!(rel.abs() < 0.01, "period {period} vs mode {t_mode}");
}
