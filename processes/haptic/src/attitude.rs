//! Roll-pitch-yaw attitude helpers of the haptic side: R = Rz(psi) Ry(theta) Rx(phi), angles
//! v = (phi, theta, psi) in rad, world angular velocity omega in rad/s, quaternions `[w, x, y, z]`.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Roll-pitch-yaw (phi, theta, psi) of a `[w, x, y, z]` quaternion, R = Rz Ry Rx.
/// A zero or non-finite quaternion gives NaNs, which callers check.
pub fn rpy_from_quaternion(q: &[f64; 4]) -> Vector3<f64> {
    let n = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = n.norm();
    if !(norm.is_finite() && norm > 1e-12) {
        return Vector3::repeat(f64::NAN);
    }
    let (r, p, y) = UnitQuaternion::from_quaternion(n).euler_angles();
    Vector3::new(r, p, y)
}

/// E(v): omega (world) = E(v) v_dot for R = Rz(psi) Ry(theta) Rx(phi).
pub fn world_rate_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    let (st, ct) = v.y.sin_cos();
    let (sp, cp) = v.z.sin_cos();
    Matrix3::new(cp * ct, -sp, 0.0, sp * ct, cp, 0.0, -st, 0.0, 1.0)
}

/// omega = E(v) v_dot (section 4.1.1).
pub fn world_rates_from_rpy_rates(v: &Vector3<f64>, v_dot: &Vector3<f64>) -> Vector3<f64> {
    world_rate_matrix(v) * v_dot
}

/// v_dot = E(v)^-1 omega; None near gimbal lock (|cos theta| < 1e-6).
pub fn rpy_rates_from_world_rates(v: &Vector3<f64>, omega: &Vector3<f64>) -> Option<Vector3<f64>> {
    let (st, ct) = v.y.sin_cos();
    if ct.abs() < 1e-6 {
        return None;
    }
    let (sp, cp) = v.z.sin_cos();
    // Closed-form inverse of E(v).
    let phi_d = (cp * omega.x + sp * omega.y) / ct;
    let theta_d = -sp * omega.x + cp * omega.y;
    let psi_d = omega.z + st * phi_d;
    Some(Vector3::new(phi_d, theta_d, psi_d))
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_helpers_agree_with_the_rotation() {
        let v = Vector3::new(0.2, -0.3, 0.77);
        let q = UnitQuaternion::from_euler_angles(v.x, v.y, v.z);
        let c = q.coords; // [x, y, z, w]
        let back = rpy_from_quaternion(&[c.w, c.x, c.y, c.z]);
        assert!((back - v).norm() < 1e-12);
        // omega from a finite difference of R(v + v_dot dt) R(v)^T.
        let v_dot = Vector3::new(0.1, -0.05, 0.3);
        let dt = 1e-7;
        let r0 = UnitQuaternion::from_euler_angles(v.x, v.y, v.z);
        let w = v + v_dot * dt;
        let r1 = UnitQuaternion::from_euler_angles(w.x, w.y, w.z);
        let omega_fd = (r1 * r0.inverse()).scaled_axis() / dt;
        let omega = world_rates_from_rpy_rates(&v, &v_dot);
        assert!((omega - omega_fd).norm() < 1e-6, "{omega} vs {omega_fd}");
        let back = rpy_rates_from_world_rates(&v, &omega).unwrap();
        assert!((back - v_dot).norm() < 1e-12);
        assert!(
            rpy_rates_from_world_rates(
                &Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0),
                &omega
            )
            .is_none()
        );
        assert!(rpy_from_quaternion(&[0.0; 4]).x.is_nan());
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
    }
}
