//! Step time of the plant for m = 8 (default parameters, 1 ms step) in a held hover.
//!
//! Each UAV is held at its start position by a crude PD position/attitude loop written here
//! (bench scaffolding, not the project's controller): it keeps the system near hover so that
//! the rope constraints stay active, as in a session. Prints p50 / p99 / p99.9 / max of the
//! wall time of `Plant::step` (plus `measure` and `clearance` separately) over 20 000 steps.
//!
//! Run: `cargo run --release -p acts-plant --example step_bench [m]` (m defaults to 8).

use std::time::Instant;

use acts_plant::{
    Actuation, ExternalForces, InitialState, Obstacle, Plant, PlantParams, PlantState,
};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

const WARMUP: usize = 2_000;
const STEPS: usize = 20_000;

/// PD hold of each UAV at `home`, compensating gravity and the nominal cable pull `t_nom`
/// (feeding back the measured tension would close a positive loop through the stiff rope).
fn hold(p: &PlantParams, s: &PlantState, home: &[Vector3<f64>], t_nom: f64) -> Actuation {
    let u = &p.uav;
    let j = Matrix3::from_diagonal(&u.inertia);
    let mut act = Actuation::default();
    for (i, h) in home.iter().enumerate().take(s.m) {
        let q = &s.uav[i];
        let c = &s.cable[i];
        let n = (q.anchor - c.attachment).normalize();
        // Desired force: gravity + cable pull (t n on the UAV is -t n) + PD on position.
        let f = u.mass
            * (Vector3::new(0.0, 0.0, p.solver.gravity)
                - 4.0 * (q.position - h)
                - 4.0 * q.velocity)
            + t_nom * n;
        let b3 = q.rotation.column(2).into_owned();
        act.uav[i].thrust = f.dot(&b3);
        let b3_des = f.normalize();
        // Tilt error in the body frame, plus yaw back to zero.
        let mut e = q.rotation.transpose() * b3.cross(&b3_des);
        e.z = -q.orientation.euler_angles().2;
        let w = q.angular_velocity;
        act.uav[i].torque = j * (400.0 * e - 40.0 * w) + w.cross(&(j * w));
    }
    act
}

fn percentiles(v: &mut [f64]) -> (f64, f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), at(0.999), v[v.len() - 1])
}

fn main() {
    let mut p = PlantParams::default();
    if let Some(m) = std::env::args()
        .nth(1)
        .and_then(|a| a.parse::<usize>().ok())
    {
        p.cables = acts_plant::CableParams::ring(m, 0.3, 0.1, 1.0);
    }
    // A wall 2 m beside the formation: clearance has one obstacle to query.
    p.obstacles.push(Obstacle::Cuboid {
        center: Vector3::new(3.5, 0.0, 2.0),
        half_extents: Vector3::new(0.1, 5.0, 5.0),
        yaw: 0.0,
    });
    let init = InitialState::symmetric(
        &p,
        Vector3::new(0.0, 0.0, 2.0),
        UnitQuaternion::identity(),
        40f64.to_radians(),
        30f64.to_radians(),
    );
    let home: Vec<Vector3<f64>> = init.uav.iter().take(p.m()).map(|u| u.position).collect();
    let mut plant = Plant::new(p.clone(), &init).expect("valid parameters");
    let ext = ExternalForces::zero();
    // Symmetric statics: m t sin(eta) = m_p g.
    let t_nom = p.payload.mass * p.solver.gravity / (p.m() as f64 * 40f64.to_radians().sin());
    let mut step_us = Vec::with_capacity(STEPS);
    let mut meas_us = Vec::with_capacity(STEPS);
    let mut clear_us = Vec::with_capacity(STEPS);
    let mut min_clear = f64::INFINITY;
    for k in 0..WARMUP + STEPS {
        let act = hold(&p, plant.state(), &home, t_nom);
        let t0 = Instant::now();
        plant.step(&act, &ext).expect("finite inputs");
        let t1 = Instant::now();
        let m = plant.measure();
        let t2 = Instant::now();
        let c = plant.clearance();
        let t3 = Instant::now();
        std::hint::black_box(&m);
        min_clear = min_clear.min(c.min);
        if k >= WARMUP {
            step_us.push((t1 - t0).as_secs_f64() * 1e6);
            meas_us.push((t2 - t1).as_secs_f64() * 1e6);
            clear_us.push((t3 - t2).as_secs_f64() * 1e6);
        }
    }
    let s = plant.state();
    let t: Vec<String> = s.cable[..s.m]
        .iter()
        .map(|c| format!("{:.3}", c.tension))
        .collect();
    let stretch: Vec<String> = (0..s.m)
        .map(|i| format!("{:.1}", (s.cable[i].distance - p.cables[i].length) * 1e6))
        .collect();
    println!(
        "m = {}, dt = {} s, {} steps after {} warm-up",
        s.m, p.solver.dt, STEPS, WARMUP
    );
    for (name, v) in [
        ("step", &mut step_us),
        ("measure", &mut meas_us),
        ("clearance", &mut clear_us),
    ] {
        let (p50, p99, p999, max) = percentiles(v);
        println!(
            "{name:>9}: p50 {p50:.2} us  p99 {p99:.2} us  p99.9 {p999:.2} us  max {max:.2} us"
        );
    }
    println!("tensions (N): {}  (statics {t_nom:.3})", t.join(" "));
    println!("stretch (um): {}", stretch.join(" "));
    println!(
        "payload z drift {:.2e} m, min clearance {:.3} m",
        s.payload.position.z - 2.0,
        min_clear
    );
}
