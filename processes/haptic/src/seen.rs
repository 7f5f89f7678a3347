//! The payload pose the person sees: world position (m) and roll-pitch-yaw (rad,
//! R = Rz Ry Rx), from the measured (noisy) plant state.

use crate::attitude::rpy_from_quaternion;
use acts_shm_types::{MAX_UAVS, SystemState};
use nalgebra::Vector3;

/// The payload pose the person sees (world).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeenPayload {
    /// Position p (m).
    pub position: Vector3<f64>,
    /// Roll-pitch-yaw v (rad), R = Rz Ry Rx.
    pub rpy: Vector3<f64>,
    /// The UAVs' positions (m; entries beyond the formation's count are unused): what blocks
    /// the system is on the screen too.
    pub uav: [Vector3<f64>; MAX_UAVS],
    /// The round trip from a command to the plant state that shows it (s), as the station
    /// measures it: one plant tick on one machine, more behind a link.
    pub round_trip_s: f64,
}

impl SeenPayload {
    /// The measured (noisy) pose of a plant state.
    pub fn from_system(s: &SystemState) -> Self {
        Self {
            position: Vector3::from(s.payload_position),
            rpy: rpy_from_quaternion(&s.payload_orientation),
            uav: s.uav_position.map(Vector3::from),
            round_trip_s: 0.0,
        }
    }

    pub(crate) fn is_finite(&self) -> bool {
        self.position
            .iter()
            .chain(self.rpy.iter())
            .all(|x| x.is_finite())
            && self.round_trip_s.is_finite()
    }
}
