//! Where the bodies of a plant state are, for drawings (3D scene, top views).
//!
//! World frame z up, metres. Payload pose (p, R) from the state, attachment points
//! b_i = p + R P_b_i, UAV anchors a_i = x_i + R_i Q_anchor (the cable hangs from the anchor,
//! below the UAV's centre of mass), quaternions `[w, x, y, z]`.

use acts_config::Config;
use acts_shm_types::{MAX_UAVS, SystemState};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The fixed geometry of a session.
#[derive(Debug, Clone)]
pub struct Geometry {
    pub count: usize,
    pub payload_size: [f64; 3],
    pub attachments: [Vector3<f64>; MAX_UAVS],
    pub anchor_offset: Vector3<f64>,
    pub uav_radius: f64,
}

/// World positions of one state's bodies.
#[derive(Debug, Clone, Copy)]
pub struct Pose {
    pub payload: Vector3<f64>,
    pub payload_rotation: UnitQuaternion<f64>,
    pub attachment: [Vector3<f64>; MAX_UAVS],
    pub uav: [Vector3<f64>; MAX_UAVS],
    pub uav_rotation: [UnitQuaternion<f64>; MAX_UAVS],
    pub anchor: [Vector3<f64>; MAX_UAVS],
}

pub fn quat(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

impl Geometry {
    pub fn from_config(cfg: &Config) -> Self {
        let f = &cfg.system.formation;
        let mut attachments = [Vector3::zeros(); MAX_UAVS];
        for (d, s) in attachments.iter_mut().zip(&f.attachments) {
            *d = Vector3::from(*s);
        }
        Self {
            count: f.count().min(MAX_UAVS),
            payload_size: cfg.system.payload.size,
            attachments,
            anchor_offset: Vector3::from(cfg.system.uav.anchor_offset),
            uav_radius: cfg.system.uav.radius,
        }
    }

    pub fn pose(&self, s: &SystemState) -> Pose {
        let p = Vector3::from(s.payload_position);
        let r = quat(&s.payload_orientation);
        let mut out = Pose {
            payload: p,
            payload_rotation: r,
            attachment: [Vector3::zeros(); MAX_UAVS],
            uav: [Vector3::zeros(); MAX_UAVS],
            uav_rotation: [UnitQuaternion::identity(); MAX_UAVS],
            anchor: [Vector3::zeros(); MAX_UAVS],
        };
        for i in 0..self.count {
            out.attachment[i] = p + r * self.attachments[i];
            out.uav[i] = Vector3::from(s.uav_position[i]);
            out.uav_rotation[i] = quat(&s.uav_orientation[i]);
            out.anchor[i] = out.uav[i] + out.uav_rotation[i] * self.anchor_offset;
        }
        out
    }

    /// Corners of the payload's top view (x, y), in order around the box.
    pub fn payload_footprint(&self, p: &Vector3<f64>, r: &UnitQuaternion<f64>) -> [(f64, f64); 4] {
        let [a, b, _] = self.payload_size.map(|x| x / 2.0);
        [(a, b), (-a, b), (-a, -b), (a, -b)].map(|(x, y)| {
            let w = p + r * Vector3::new(x, y, 0.0);
            (w.x, w.y)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_pose_puts_cables_at_their_length() {
        let cfg = Config::default();
        let g = Geometry::from_config(&cfg);
        // The formation of the default config at rest: UAV anchors on 2 m cables at 40 deg.
        let mut s = SystemState {
            payload_position: [0.0, 0.0, 4.0],
            payload_orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let rho = cfg.system.formation.cable_length_of(0);
        for i in 0..g.count {
            let az = cfg.system.formation.azimuth_of(i);
            let el = cfg.system.formation.elevation_of(i);
            let n = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let a = Vector3::new(0.0, 0.0, 4.0) + g.attachments[i] + rho * n;
            s.uav_position[i] = (a - g.anchor_offset).into();
            s.uav_orientation[i] = [1.0, 0.0, 0.0, 0.0];
        }
        let pose = g.pose(&s);
        for i in 0..g.count {
            let len = (pose.anchor[i] - pose.attachment[i]).norm();
            assert!((len - rho).abs() < 1e-12, "cable {i}: {len} m");
            // The anchor hangs 5 cm below the UAV.
            assert!((pose.uav[i].z - pose.anchor[i].z - 0.05).abs() < 1e-12);
        }
        let fp = g.payload_footprint(&pose.payload, &pose.payload_rotation);
        assert!((fp[0].0 - 0.3).abs() < 1e-12 && (fp[2].1 + 0.3).abs() < 1e-12);
    }
}
