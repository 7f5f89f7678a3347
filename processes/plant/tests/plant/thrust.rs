//! Quadrotor actuation: thrust along body +z, torque through the TRUE inertia (Eq. 24),
//! clamping. One UAV whose cable is slack, the payload held.

use crate::common;

use acts_plant::{Actuation, CableParams, ExternalForces, InitialState, Plant, UavCommand};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// m = 1, payload pinned at the origin, UAV at (0, 0, 0.6) + anchor offset compensation: the
/// 1 m cable is slack (anchor 0.5 m from the attachment).
fn free_uav(orientation: UnitQuaternion<f64>, angular_velocity: Vector3<f64>) -> Plant {
    let mut p = common::params();
    p.cables = vec![CableParams {
        attachment: Vector3::new(0.0, 0.0, 0.1),
        length: 1.0,
    }];
    let mut init = InitialState::default();
    init.uav[0].position = Vector3::new(0.0, 0.0, 0.65);
    init.uav[0].orientation = orientation;
    init.uav[0].angular_velocity = angular_velocity;
    let mut plant = Plant::new(p, &init).unwrap();
    plant.set_payload_pinned(true);
    plant
}

fn act(thrust: f64, torque: Vector3<f64>) -> Actuation {
    let mut a = Actuation::default();
    a.uav[0] = UavCommand { thrust, torque };
    a
}

#[test]
fn thrust_equal_to_weight_hovers() {
    let mut plant = free_uav(UnitQuaternion::identity(), Vector3::zeros());
    let p0 = plant.state().uav[0].position;
    let u = plant.params().uav;
    let a = act(u.mass * plant.params().solver.gravity, Vector3::zeros());
    for _ in 0..2000 {
        let s = plant.step(&a, &ExternalForces::zero()).unwrap();
        assert_eq!(s.cable[0].tension, 0.0);
    }
    let s = plant.state();
    assert!(s.uav[0].velocity.norm() < 1e-12, "v {}", s.uav[0].velocity);
    assert!((s.uav[0].position - p0).norm() < 1e-12);
    assert!(s.uav[0].angular_velocity.norm() < 1e-12);
}

/// Tilted by roll 20 deg and yaw 30 deg: the acceleration over one step is T/m R e3 - g e3.
#[test]
fn thrust_acts_along_body_z_when_tilted() {
    let r = UnitQuaternion::from_euler_angles(20f64.to_radians(), 0.0, 30f64.to_radians());
    let mut plant = free_uav(r, Vector3::zeros());
    let (m, g, dt) = {
        let p = plant.params();
        (p.uav.mass, p.solver.gravity, p.solver.dt)
    };
    let thrust = 10.0;
    let v0 = plant.state().uav[0].velocity;
    plant
        .step(&act(thrust, Vector3::zeros()), &ExternalForces::zero())
        .unwrap();
    let acc = (plant.state().uav[0].velocity - v0) / dt;
    let expected = thrust / m * (r * Vector3::z()) - g * Vector3::z();
    assert!(
        (acc - expected).norm() < 1e-9 * expected.norm(),
        "{acc} vs {expected}"
    );
    // Horizontal component really there: the thrust is not applied along world z.
    assert!(expected.xy().norm() > 4.0);
}

/// From rest, a body torque gives omega_dot = J^-1 zeta with the TRUE inertia, in the body
/// frame, also for a yawed and pitched UAV. The controller's inertia would be off by 0.7% on x.
#[test]
fn torque_gives_angular_acceleration_with_true_inertia() {
    let r = UnitQuaternion::from_euler_angles(0.0, 10f64.to_radians(), 30f64.to_radians());
    let mut plant = free_uav(r, Vector3::zeros());
    let j = plant.params().uav.inertia;
    assert_eq!(j, Vector3::new(0.005095, 0.005217, 0.009955));
    let dt = plant.params().solver.dt;
    let zeta = Vector3::new(0.01, -0.005, 0.002);
    let weight = plant.params().uav.mass * plant.params().solver.gravity;
    plant
        .step(&act(weight, zeta), &ExternalForces::zero())
        .unwrap();
    let w = plant.state().uav[0].angular_velocity;
    let alpha = w / dt;
    let expected = zeta.component_div(&j);
    assert!(
        (alpha - expected).norm() < 1e-6 * expected.norm(),
        "{alpha} vs {expected}"
    );
    let controller = zeta.component_div(&Vector3::new(0.005131, 0.005185, 0.009955));
    assert!((alpha.x - controller.x).abs() / alpha.x.abs() > 5e-3);
}

/// Spinning about body z at 20 rad/s and x at 5 rad/s: Euler's equation
/// J omega_dot = -omega x J omega + zeta (Eq. 24) over one step, within 1%.
#[test]
fn gyroscopic_term_follows_euler_equation() {
    let w0 = Vector3::new(5.0, 0.0, 20.0);
    let mut plant = free_uav(UnitQuaternion::identity(), w0);
    let j = Matrix3::from_diagonal(&plant.params().uav.inertia);
    let dt = plant.params().solver.dt;
    let zeta = Vector3::new(0.0, 0.0, 0.01);
    plant
        .step(&act(0.0, zeta), &ExternalForces::zero())
        .unwrap();
    let w1 = plant.state().uav[0].angular_velocity;
    let alpha = (w1 - w0) / dt;
    let expected = j.try_inverse().unwrap() * (zeta - w0.cross(&(j * w0)));
    // omega_dot_y = 100 (J_z - J_x) / J_y ~ 93 rad/s^2, from the gyroscopic term alone.
    assert!(expected.y > 90.0);
    assert!(
        (alpha - expected).norm() < 0.01 * expected.norm(),
        "{alpha} vs {expected}"
    );
}

#[test]
fn inputs_are_clamped_and_counted() {
    let mut plant = free_uav(UnitQuaternion::identity(), Vector3::zeros());
    let (m, g, dt, tmax, zmax) = {
        let p = plant.params();
        (
            p.uav.mass,
            p.solver.gravity,
            p.solver.dt,
            p.uav.thrust_max,
            p.uav.torque_max,
        )
    };
    assert_eq!(tmax, 20.0);
    let v0 = plant.state().uav[0].velocity;
    plant
        .step(&act(100.0, Vector3::zeros()), &ExternalForces::zero())
        .unwrap();
    let az = (plant.state().uav[0].velocity.z - v0.z) / dt;
    assert!((az - (tmax / m - g)).abs() < 1e-9);
    assert_eq!(plant.counters().thrust_clamped, 1);

    let v1 = plant.state().uav[0].velocity;
    plant
        .step(&act(-5.0, Vector3::zeros()), &ExternalForces::zero())
        .unwrap();
    let az = (plant.state().uav[0].velocity.z - v1.z) / dt;
    assert!(
        (az + g).abs() < 1e-9,
        "negative thrust must clamp to 0: {az}"
    );
    assert_eq!(plant.counters().thrust_clamped, 2);

    let w1 = plant.state().uav[0].angular_velocity;
    plant
        .step(
            &act(m * g, Vector3::new(5.0, 0.0, 0.0)),
            &ExternalForces::zero(),
        )
        .unwrap();
    let ax = (plant.state().uav[0].angular_velocity.x - w1.x) / dt;
    let j = plant.params().uav.inertia;
    assert!((ax - zmax.x / j.x).abs() < 1e-6 * ax);
    assert_eq!(plant.counters().torque_clamped, 1);
}

/// A disturbance force on the UAV acts at its centre of mass: pure translation.
#[test]
fn uav_disturbance_force_translates_only() {
    let mut plant = free_uav(UnitQuaternion::identity(), Vector3::zeros());
    let (m, g, dt) = {
        let p = plant.params();
        (p.uav.mass, p.solver.gravity, p.solver.dt)
    };
    let mut ext = ExternalForces::zero();
    ext.uav[0] = Vector3::new(2.0, -1.0, 0.0);
    plant.step(&act(m * g, Vector3::zeros()), &ext).unwrap();
    let s = plant.state();
    assert!((s.uav[0].velocity / dt - ext.uav[0] / m).norm() < 1e-9);
    assert!(s.uav[0].angular_velocity.norm() < 1e-15);
}
