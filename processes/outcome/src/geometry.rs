//! Where the bodies of a plant state are, for drawings (3D scene, top views).
//!
//! World frame z up, metres. Payload pose (p, R) from the state, attachment points
//! b_i = p + R P_b_i, UAV anchors a_i = x_i + R_i Q_anchor (the cable hangs from the anchor,
//! below the UAV's centre of mass), quaternions `[w, x, y, z]`.
//!
//! Separation of the formation from itself ([`Pose::uav_separation`],
//! [`Pose::cable_distance`]): a UAV is the sphere of `system.uav.radius` about its centre of
//! mass, a cable the straight segment from `b_i` to `a_i` (taut). UAV separation is surface to
//! surface (negative: the spheres overlap); cable distance is between the centre lines (0: two
//! cables cross).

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

/// The closest pair of two parts of the formation and how far apart they are (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    pub distance: f64,
    /// The two indices, the smaller first.
    pub pair: (usize, usize),
}

/// The pair `i < j < count` with the smallest `distance(i, j)`; a NaN distance counts as the
/// closest (the cautious answer).
fn closest_pair(count: usize, distance: impl Fn(usize, usize) -> f64) -> Option<Closest> {
    let mut best: Option<Closest> = None;
    for i in 0..count.min(MAX_UAVS) {
        for j in i + 1..count.min(MAX_UAVS) {
            let d = distance(i, j);
            let d = if d.is_nan() { f64::NEG_INFINITY } else { d };
            if best.is_none_or(|b| d < b.distance) {
                best = Some(Closest {
                    distance: d,
                    pair: (i, j),
                });
            }
        }
    }
    best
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

impl Pose {
    /// The two UAVs nearest each other among the first `count` and their surface-to-surface
    /// separation (m) as spheres of `radius`; `None` with fewer than two.
    pub fn uav_separation(&self, count: usize, radius: f64) -> Option<Closest> {
        closest_pair(count, |i, j| {
            (self.uav[i] - self.uav[j]).norm() - 2.0 * radius
        })
    }

    /// The two cables nearest each other among the first `count` and the distance between
    /// their centre lines (m); `None` with fewer than two.
    pub fn cable_distance(&self, count: usize) -> Option<Closest> {
        use parry3d_f64::math::{Pose as Iso, Vector};
        use parry3d_f64::query::details::distance_segment_segment;
        use parry3d_f64::shape::Segment;
        let cable = |i: usize| {
            Segment::new(
                Vector::from(self.attachment[i]),
                Vector::from(self.anchor[i]),
            )
        };
        closest_pair(count, |i, j| {
            distance_segment_segment(&Iso::IDENTITY, &cable(i), &cable(j))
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

    /// A pose of `count` UAVs at `uav` whose cables run from `b` to the UAVs (anchors at the
    /// UAVs' centres: what the separation is measured between).
    fn pose_of(b: &[[f64; 3]], uav: &[[f64; 3]]) -> Pose {
        let mut p = Pose {
            payload: Vector3::zeros(),
            payload_rotation: UnitQuaternion::identity(),
            attachment: [Vector3::zeros(); MAX_UAVS],
            uav: [Vector3::zeros(); MAX_UAVS],
            uav_rotation: [UnitQuaternion::identity(); MAX_UAVS],
            anchor: [Vector3::zeros(); MAX_UAVS],
        };
        for (i, (b, u)) in b.iter().zip(uav).enumerate() {
            p.attachment[i] = Vector3::from(*b);
            p.uav[i] = Vector3::from(*u);
            p.anchor[i] = p.uav[i];
        }
        p
    }

    #[test]
    fn separation_is_surface_to_surface_and_cables_that_cross_touch() {
        // Three UAVs 2 m above the payload: 0 and 1 are 0.6 m apart (0.1 m between their
        // 0.25 m spheres), 2 is far. Cables 0 and 1 run parallel 0.6 m apart, cable 2 crosses
        // cable 1's line: 0 between them.
        let p = pose_of(
            &[[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.0, 1.0, 1.0]],
            &[[0.0, 0.0, 2.0], [0.6, 0.0, 2.0], [1.2, -1.0, 1.0]],
        );
        let s = p.uav_separation(3, 0.25).unwrap();
        assert_eq!(s.pair, (0, 1));
        assert!((s.distance - 0.1).abs() < 1e-12, "{s:?}");
        let c = p.cable_distance(3).unwrap();
        assert_eq!(c.pair, (1, 2));
        assert!(c.distance.abs() < 1e-12, "{c:?}");
        // Spheres inside each other: negative, by how much they overlap.
        let p = pose_of(
            &[[0.0; 3], [0.1, 0.0, 0.0]],
            &[[0.0, 0.0, 2.0], [0.3, 0.0, 2.0]],
        );
        let s = p.uav_separation(2, 0.25).unwrap();
        assert!((s.distance + 0.2).abs() < 1e-12, "{s:?}");
        // Cables 0.1 m apart at the payload, 0.3 m at the UAVs: the nearest ends count.
        assert!((p.cable_distance(2).unwrap().distance - 0.1).abs() < 1e-12);
        // One UAV has no pair; a NaN position is the closest (the cautious answer).
        assert_eq!(p.uav_separation(1, 0.25), None);
        let p = pose_of(
            &[[0.0; 3]; 3],
            &[[0.0, 0.0, 2.0], [5.0, 0.0, 2.0], [f64::NAN; 3]],
        );
        assert_eq!(
            p.uav_separation(3, 0.25).unwrap().distance,
            f64::NEG_INFINITY
        );
    }
}
