//! Tension extraction checked against statics: rope impulse * solver_iterations / dt_rapier
//! must equal the static cable force.

use crate::common;

use acts_plant::{Actuation, CableParams, ExternalForces, InitialState, Plant, UavInitial};
use nalgebra::{UnitQuaternion, Vector3};

/// Symmetric 8-cable rig, elevation 40 deg, UAVs held: after settling the tensions equal the
/// least-squares statics solution (all equal to m g / (8 sin 40 deg) = 2.8615 N by symmetry)
/// within 1%, and the payload is at rest.
#[test]
fn symmetric_eight_cables_match_least_squares_statics() {
    let p = common::params();
    let init = common::symmetric_init(&p);
    let mut plant = common::pinned_rig(p.clone(), &init);
    let (a, e) = (Actuation::default(), ExternalForces::zero());
    for _ in 0..3000 {
        plant.step(&a, &e).unwrap();
    }
    let s = *plant.state();
    let all: Vec<usize> = (0..8).collect();
    let t_ls = common::statics_tensions(&s, &all, p.payload.mass, p.solver.gravity);
    let t_sym = p.payload.mass * p.solver.gravity / (8.0 * common::elevation().sin());
    for i in 0..8 {
        let t = s.cable[i].tension;
        assert!(
            ((t - t_ls[i]) / t_ls[i]).abs() < 0.01,
            "cable {i}: rapier {t:.5} N vs statics {:.5} N",
            t_ls[i]
        );
        assert!((t_ls[i] - t_sym).abs() < 1e-3 * t_sym);
        assert!(!s.cable[i].slack);
    }
    assert!(s.payload.velocity.norm() < 1e-6);
    assert!(s.payload.angular_velocity.norm() < 1e-6);
    // The payload sank only by the ropes' stretch (tens of micrometres at most).
    assert!((s.payload.position - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-4);
}

/// One cable, payload hanging straight below a held anchor: t = m_p g for any number of
/// solver iterations and plant substeps, which pins down the factor iterations / dt_rapier.
#[test]
fn tension_formula_holds_for_iterations_and_substeps() {
    for (iters, substeps) in [(1, 1), (2, 1), (4, 1), (8, 1), (4, 3), (2, 5)] {
        let mut p = common::params();
        p.cables = vec![CableParams {
            attachment: Vector3::new(0.0, 0.0, 0.1),
            length: 1.0,
        }];
        p.solver.solver_iterations = iters;
        p.solver.substeps = substeps;
        let mut init = InitialState {
            payload_position: Vector3::new(0.0, 0.0, 1.0),
            ..InitialState::default()
        };
        init.uav[0] = UavInitial {
            position: Vector3::new(0.0, 0.0, 2.1) - p.uav.anchor_offset,
            ..UavInitial::default()
        };
        let mut plant = common::pinned_rig(p.clone(), &init);
        let (a, e) = (Actuation::default(), ExternalForces::zero());
        for _ in 0..2000 {
            plant.step(&a, &e).unwrap();
        }
        let t = plant.state().cable[0].tension;
        let w = p.payload.mass * p.solver.gravity;
        assert!(
            ((t - w) / w).abs() < 1e-4,
            "iterations {iters}, substeps {substeps}: tension {t} N vs weight {w} N"
        );
    }
}

/// A free UAV with thrust = (own weight + payload weight) carries a hanging payload in a
/// steady hover: the cable holds the payload's weight, nothing accelerates. The anchor is
/// below the CoM, the cable vertical, so no torque either. Also reports the rope stretch under
/// a 3 N load (payload of 3 N weight).
#[test]
fn free_uav_carries_hanging_payload() {
    let mut p = common::params();
    p.payload.mass = 3.0 / p.solver.gravity;
    p.cables = vec![CableParams {
        attachment: Vector3::new(0.0, 0.0, 0.1),
        length: 1.0,
    }];
    let mut init = InitialState {
        payload_position: Vector3::new(0.0, 0.0, 1.0),
        ..InitialState::default()
    };
    init.uav[0].position = Vector3::new(0.0, 0.0, 2.1) - p.uav.anchor_offset;
    let mut plant = Plant::new(p.clone(), &init).unwrap();
    let thrust = (p.uav.mass + p.payload.mass) * p.solver.gravity;
    let a = Actuation::uniform_thrust(1, thrust);
    let e = ExternalForces::zero();
    for _ in 0..3000 {
        plant.step(&a, &e).unwrap();
    }
    let s = plant.state();
    let t = s.cable[0].tension;
    assert!((t - 3.0).abs() < 3e-3, "tension {t} N, expected 3 N");
    let stretch = s.cable[0].distance - 1.0;
    println!("stretch under 3 N, free UAV: {:.2} um", stretch * 1e6);
    assert!(stretch > 0.0 && stretch < 1e-4, "stretch {stretch} m");
    assert!(s.uav[0].velocity.norm() < 1e-3);
    assert!(s.payload.velocity.norm() < 1e-3);
    assert!(s.uav[0].orientation.angle() < 1e-9);

    // Same load from a held anchor.
    let mut rig = common::pinned_rig(p.clone(), &init);
    for _ in 0..3000 {
        rig.step(&Actuation::default(), &e).unwrap();
    }
    let stretch_rig = rig.state().cable[0].distance - 1.0;
    println!(
        "stretch under 3 N, held anchor: {:.2} um",
        stretch_rig * 1e6
    );
    assert!(stretch_rig > 0.0 && stretch_rig < 1e-4);
    let _ = UnitQuaternion::<f64>::identity();
}
