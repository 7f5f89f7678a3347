//! The one place where nalgebra types (this crate's public API) meet the glam types of
//! rapier 0.36 / parry 0.31 (`DVec3`, `DQuat`, `DPose3`). Pure component copies, no frame change.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};

/// nalgebra vector to glam vector.
#[inline]
pub(crate) fn vec_to_r(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// glam vector to nalgebra vector.
#[inline]
pub(crate) fn vec_from_r(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra unit quaternion to glam quaternion (both body-to-world).
#[inline]
pub(crate) fn quat_to_r(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// glam quaternion to nalgebra unit quaternion, renormalised (rapier integrates linearised).
#[inline]
pub(crate) fn quat_from_r(q: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q.w, q.x, q.y, q.z))
}

/// nalgebra isometry to glam pose.
#[inline]
pub(crate) fn iso_to_r(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(vec_to_r(&iso.translation.vector), quat_to_r(&iso.rotation))
}

/// Translation + rotation to glam pose.
#[inline]
pub(crate) fn pose_to_r(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Pose {
    iso_to_r(&Isometry3::from_parts(Translation3::from(*p), *q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_preserves_rotation_action() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let v = Vector3::new(0.1, -2.0, 0.7);
        let rq = quat_to_r(&q);
        let rotated_r = vec_from_r(rq * vec_to_r(&v));
        assert!((rotated_r - q * v).norm() < 1e-14);
        let back = quat_from_r(rq);
        assert!(back.angle_to(&q) < 1e-12);
        let pose = pose_to_r(&v, &q);
        let moved = vec_from_r(pose * vec_to_r(&Vector3::x()));
        assert!((moved - (q * Vector3::x() + v)).norm() < 1e-14);
    }
}
