//! Ground-truth (and, with noise, measured) state of the plant after a step, and the initial
//! state given by the caller.
//!
//! Frames (paper, section 3): world z up. Payload: position p of its centre of mass, rotation
//! R = W_R_P (quaternion and matrix), velocity p_dot, angular velocity omega in the WORLD frame.
//! UAV i: centre-of-mass position, rotation W_R_Qi, velocity, angular velocity in the BODY frame
//! (Eq. 24). Cable i: tension t_i >= 0 (N), pulling the payload along +n_i and the UAV along
//! -n_i; n_i points from the attachment B_i to the anchor A_i.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use acts_shm_types::MAX_UAVS;

/// Payload state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadState {
    /// Centre of mass p (m, world).
    pub position: Vector3<f64>,
    /// W_R_P as a unit quaternion.
    pub orientation: UnitQuaternion<f64>,
    /// W_R_P as a rotation matrix (same rotation as `orientation`).
    pub rotation: Matrix3<f64>,
    /// p_dot (m/s, world).
    pub velocity: Vector3<f64>,
    /// omega (rad/s, world frame).
    pub angular_velocity: Vector3<f64>,
    /// p_ddot over the last step, backward difference of the velocity (m/s^2, world).
    pub acceleration: Vector3<f64>,
    /// omega_dot over the last step, backward difference (rad/s^2, world).
    pub angular_acceleration: Vector3<f64>,
}

impl Default for PayloadState {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            rotation: Matrix3::identity(),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    }
}

/// State of one quadrotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavState {
    /// Centre of mass (m, world).
    pub position: Vector3<f64>,
    /// W_R_Q as a unit quaternion.
    pub orientation: UnitQuaternion<f64>,
    /// W_R_Q as a rotation matrix.
    pub rotation: Matrix3<f64>,
    /// Velocity of the centre of mass (m/s, world).
    pub velocity: Vector3<f64>,
    /// Q_omega, angular velocity in the body frame (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Cable anchor A_i (m, world) = position + W_R_Q * anchor_offset.
    pub anchor: Vector3<f64>,
}

impl Default for UavState {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            rotation: Matrix3::identity(),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            anchor: Vector3::zeros(),
        }
    }
}

/// State of one cable.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CableState {
    /// Tension t_i (N), >= 0: mean over the rapier steps of the plant step; exactly 0 when the
    /// rope constraint applied no impulse.
    pub tension: f64,
    /// True when the cable carried no tension during the step (`tension == 0`).
    pub slack: bool,
    /// Current anchor distance |A_i - B_i| (m); equals the length when taut (up to the solver's
    /// stretch), smaller when slack.
    pub distance: f64,
    /// Attachment point B_i (m, world) = p + R * P_b_i.
    pub attachment: Vector3<f64>,
}

/// Plant state after a step. The same type carries the ground truth and the measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Number of plant steps taken since construction.
    pub step: u64,
    /// Simulated time (s) = step * dt.
    pub time: f64,
    /// Active number of UAVs / cables m.
    pub m: usize,
    /// Payload.
    pub payload: PayloadState,
    /// UAVs (first m valid).
    pub uav: [UavState; MAX_UAVS],
    /// Cables (first m valid).
    pub cable: [CableState; MAX_UAVS],
}

impl Default for PlantState {
    fn default() -> Self {
        Self {
            step: 0,
            time: 0.0,
            m: 0,
            payload: PayloadState::default(),
            uav: [UavState::default(); MAX_UAVS],
            cable: [CableState::default(); MAX_UAVS],
        }
    }
}

/// A sensor reading: same shape as the ground truth, with Gaussian noise (see [`crate::sensor`]).
pub type MeasuredState = PlantState;

/// Initial state of one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavInitial {
    /// Centre of mass (m, world).
    pub position: Vector3<f64>,
    /// W_R_Q.
    pub orientation: UnitQuaternion<f64>,
    /// Velocity (m/s, world).
    pub velocity: Vector3<f64>,
    /// Angular velocity in the body frame (rad/s).
    pub angular_velocity: Vector3<f64>,
}

impl Default for UavInitial {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
        }
    }
}

/// Initial state given by the caller (e.g. a trimmed hover computed by the lead process).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialState {
    /// Payload centre of mass (m, world).
    pub payload_position: Vector3<f64>,
    /// W_R_P.
    pub payload_orientation: UnitQuaternion<f64>,
    /// Payload velocity (m/s, world).
    pub payload_velocity: Vector3<f64>,
    /// Payload angular velocity (rad/s, world).
    pub payload_angular_velocity: Vector3<f64>,
    /// UAVs (first m used).
    pub uav: [UavInitial; MAX_UAVS],
}

impl Default for InitialState {
    fn default() -> Self {
        Self {
            payload_position: Vector3::zeros(),
            payload_orientation: UnitQuaternion::identity(),
            payload_velocity: Vector3::zeros(),
            payload_angular_velocity: Vector3::zeros(),
            uav: [UavInitial::default(); MAX_UAVS],
        }
    }
}
