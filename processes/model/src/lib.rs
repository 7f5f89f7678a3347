//! Model of the cable-suspended aerial transportation system (paper, section 3), and the pure
//! geometry and algorithms that several processes share: the desired formation ([`formation`],
//! section 4.1.1), the obstacle geometry ([`obstacle`]), the tension distribution
//! ([`tension`], section 4.3.1) and the smooth stop every hold brakes along ([`braking`]).
//!
//! Pure math, no state, no allocation in the per-cycle functions. Conventions (section 3):
//! world frame z up, gravity `-GRAVITY * e3`, SI units. The payload pose is `(p, R)` with
//! `R = W_R_P`; its twist is `x_dot = [p_dot; omega]` with `omega` in the WORLD frame. Cable `i`
//! runs from the attachment point `B_i` (`b_i = R * P_b_i`) to the UAV anchor `A_i` along the
//! unit vector `n_i`, with fixed length `rho_i` (Eq. 1). The cable pulls the payload with
//! `+t_i n_i` and the UAV with `-t_i n_i`.
//!
//! Per-cable inputs are slices of a common length `m <= MAX_CABLES`; per-cable outputs are
//! fixed arrays [`PerCable`] whose first `m` entries are active and the rest zero. Stacked
//! matrices (`J_R`, `J_K`, `N`, the wrench matrix) have `3m` (or `m`) active rows/columns.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod braking;
mod error;
pub mod formation;
pub mod kinematics;
pub mod obstacle;
pub mod payload;
pub mod polar;
pub mod quadrotor;
pub mod so3;
pub mod tension;

pub use error::{ModelError, ParamError};
pub use formation::{Formation, FormationCable, Hover};
pub use kinematics::{
    AnchorKinematics, CableGeometry, CableMotion, PayloadMotion, anchor_positions,
    attachment_points, cable_angular_velocity, cable_directions, cables_matrix, forward_kinematics,
    integrate_unit_vector, j_k, j_r, stack, stacked_g, wrench_matrix,
};
pub use obstacle::{MeshClass, Obstacle, ObstacleError};
pub use payload::PayloadInertia;
pub use polar::{
    PolarRates, angle_rates, angles_from_direction, direction_from_angles, polar_kinematics,
};
pub use quadrotor::QuadrotorModel;
pub use so3::{
    body_rates_from_rpy_rates, rotation_exp, rotation_from_rpy, rotation_log, rpy_from_rotation,
    rpy_rate_matrix, rpy_rate_matrix_inverse, rpy_rates_from_body_rates,
    rpy_rates_from_world_rates, skew, world_acceleration_from_rpy, world_rate_matrix,
    world_rate_matrix_inverse, world_rates_from_rpy_rates, wrap_angle,
};

use nalgebra::SMatrix;

/// Capacity of every per-cable array and stacked matrix.
pub const MAX_CABLES: usize = 16;

/// Rows of the stacked anchor vector `chi` at full capacity (`3 * MAX_CABLES`).
pub const MAX_STACKED: usize = 3 * MAX_CABLES;

/// Gravitational acceleration, m/s^2 (gravity is `-GRAVITY * e3`).
pub const GRAVITY: f64 = 9.81;

/// The wrench the cables apply to hold a payload of `mass` (kg) at rest, world frame:
/// `[0, 0, m g, 0, 0, 0]` (N, N m).
pub fn gravity_wrench(mass: f64) -> nalgebra::Vector6<f64> {
    nalgebra::Vector6::new(0.0, 0.0, mass * GRAVITY, 0.0, 0.0, 0.0)
}

/// Wrench matrix `J_R^T N` of Eq. 21: column `i` is `[n_i; b_i x n_i]`, `m` active columns.
pub type WrenchMatrix = SMatrix<f64, 6, MAX_CABLES>;

/// A stacked `3m x 6` Jacobian (`J_R`, `J_K` of Eqs. 13-14, or `G = [I, -[b_i]x]`), `3m` active rows.
pub type CableJacobian = SMatrix<f64, MAX_STACKED, 6>;

/// The block-diagonal `3m x m` cables configuration matrix `N` of Eq. 3.
pub type CablesMatrix = SMatrix<f64, MAX_STACKED, MAX_CABLES>;

/// One value per cable; the first `m` entries are active, the rest are zero.
pub type PerCable<T> = [T; MAX_CABLES];

/// Tolerance on `|n| - 1` accepted for cable directions.
pub const UNIT_TOLERANCE: f64 = 1e-6;

/// Shortest cable (m) for which a direction is defined in [`cable_directions`].
pub const MIN_CABLE_LENGTH: f64 = 1e-9;

/// Checks that `m <= MAX_CABLES` and that every named length equals `m`.
pub(crate) fn check_lengths(m: usize, lengths: &[(&'static str, usize)]) -> Result<(), ModelError> {
    if m > MAX_CABLES {
        return Err(ModelError::TooManyCables { m });
    }
    for &(what, found) in lengths {
        if found != m {
            return Err(ModelError::LengthMismatch {
                what,
                expected: m,
                found,
            });
        }
    }
    Ok(())
}

/// Checks that every direction is a unit vector within [`UNIT_TOLERANCE`].
pub(crate) fn check_unit(n: &[nalgebra::Vector3<f64>]) -> Result<(), ModelError> {
    for (index, ni) in n.iter().enumerate() {
        let norm = ni.norm();
        if norm.is_nan() || (norm - 1.0).abs() > UNIT_TOLERANCE {
            return Err(ModelError::NotUnitDirection { index, norm });
        }
    }
    Ok(())
}
