//! Shared helpers of the integration tests: rigs built from the public API and the statics
//! solution computed independently of the plant (wrench matrix, Eq. 21, and its pseudo-inverse).
#![allow(dead_code)]

use acts_plant::{InitialState, Plant, PlantParams, PlantState};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};

/// Nominal cable elevation (rad).
pub fn elevation() -> f64 {
    40f64.to_radians()
}

/// Alternating azimuth twist of the default rig (rad): gives the wrench matrix rank 6.
pub fn twist() -> f64 {
    30f64.to_radians()
}

/// Default parameters without sensor noise.
pub fn params() -> PlantParams {
    PlantParams {
        sensor: acts_plant::SensorParams::noiseless(0),
        ..PlantParams::default()
    }
}

/// Symmetric start of `p` with the payload at (0, 0, 2).
pub fn symmetric_init(p: &PlantParams) -> InitialState {
    InitialState::symmetric(
        p,
        Vector3::new(0.0, 0.0, 2.0),
        UnitQuaternion::identity(),
        elevation(),
        twist(),
    )
}

/// A plant with every UAV pinned (a rig holding the anchors).
pub fn pinned_rig(p: PlantParams, init: &InitialState) -> Plant {
    let m = p.m();
    let mut plant = Plant::new(p, init).expect("valid rig");
    for i in 0..m {
        plant.set_uav_pinned(i, true).unwrap();
    }
    plant
}

/// Wrench matrix of Eq. 21 for the cables selected by `active` (column i = [n_i; b_i x n_i]),
/// from the geometry of the state.
pub fn wrench_matrix(s: &PlantState, active: &[usize]) -> DMatrix<f64> {
    let mut w = DMatrix::zeros(6, active.len());
    for (c, &i) in active.iter().enumerate() {
        let n = (s.uav[i].anchor - s.cable[i].attachment).normalize();
        let b = s.cable[i].attachment - s.payload.position;
        let bn = b.cross(&n);
        for k in 0..3 {
            w[(k, c)] = n[k];
            w[(k + 3, c)] = bn[k];
        }
    }
    w
}

/// Minimum-norm tensions that balance the payload's weight: t = W^T (W W^T)^-1 [0 0 m g 0 0 0]
/// (least squares; W must have rank 6).
pub fn statics_tensions(s: &PlantState, active: &[usize], mass: f64, g: f64) -> DVector<f64> {
    let w = wrench_matrix(s, active);
    let mut rhs = DVector::zeros(6);
    rhs[2] = mass * g;
    let wwt = &w * w.transpose();
    let min_eig = wwt.symmetric_eigenvalues().min();
    assert!(
        min_eig > 1e-6,
        "wrench matrix rank-deficient (min eigenvalue {min_eig})"
    );
    w.transpose() * wwt.try_inverse().expect("W W^T invertible") * rhs
}
