//! Inputs of one plant step, held constant over the step (zero-order hold).
//!
//! Per UAV: collective thrust tau_i along body +z (N) and body torque zeta_i (N m, body frame),
//! as in Eqs. 23-24. External (disturbance) forces in the world frame (N), applied at the
//! centres of mass of the payload and of each UAV (section 5.2).

use nalgebra::Vector3;

use acts_shm_types::MAX_UAVS;

/// Command of one quadrotor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UavCommand {
    /// Collective thrust along body +z (N); clamped to [0, `UavParams::thrust_max`].
    pub thrust: f64,
    /// Body torque (N m, body frame); each component clamped to +-`UavParams::torque_max`.
    pub torque: Vector3<f64>,
}

/// Commands of all UAVs; entries at and above m are ignored.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Actuation {
    /// One command per UAV.
    pub uav: [UavCommand; MAX_UAVS],
}

impl Actuation {
    /// Every one of the first `m` UAVs gets `thrust` and zero torque.
    pub fn uniform_thrust(m: usize, thrust: f64) -> Self {
        let mut a = Self::default();
        for c in a.uav.iter_mut().take(m) {
            c.thrust = thrust;
        }
        a
    }
}

/// Disturbance forces (N, at the centres of mass) and torques (N m) of one step, world frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExternalForces {
    /// Force on the payload.
    pub payload: Vector3<f64>,
    /// Force on each UAV; entries at and above m are ignored.
    pub uav: [Vector3<f64>; MAX_UAVS],
    /// Torque on the payload (N m).
    pub payload_torque: Vector3<f64>,
    /// Torque on each UAV (N m).
    pub uav_torque: [Vector3<f64>; MAX_UAVS],
}

impl ExternalForces {
    /// No disturbance.
    pub fn zero() -> Self {
        Self::default()
    }
}
