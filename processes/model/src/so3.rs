//! Rotations: skew operator, roll-pitch-yaw angles, angle-rate maps, exp/log on SO(3).
//!
//! `R = W_R_B` maps body coordinates to world. Roll-pitch-yaw `v = (phi, theta, psi)` with
//! `R = Rz(psi) * Ry(theta) * Rx(phi)` (ZYX). Angles in rad, rates in rad/s.
//! Rate maps: `v_dot = E(v) * B_omega` (body angular velocity, Eq. 44) and
//! `W_omega = T(v) * v_dot` (world angular velocity, 4.1.1). Both are singular at
//! `cos(theta) = 0`; the maps that need the inverse return `None` there.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Below this `|cos(theta)|` the rpy rate maps are treated as singular (gimbal lock).
pub const GIMBAL_EPS: f64 = 1e-9;

/// Skew-symmetric matrix `[v]x`, so that `skew(v) * w = v x w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `R = Rz(psi) Ry(theta) Rx(phi)` from `v = (phi, theta, psi)`.
pub fn rotation_from_rpy(v: &Vector3<f64>) -> Matrix3<f64> {
    let (sf, cf) = v.x.sin_cos();
    let (st, ct) = v.y.sin_cos();
    let (sp, cp) = v.z.sin_cos();
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// Roll-pitch-yaw of `r`, with `theta` in `[-pi/2, pi/2]`, `phi, psi` in `(-pi, pi]`.
/// At gimbal lock (`cos(theta) = 0`) the roll is set to 0 and the yaw absorbs the rotation.
pub fn rpy_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let ct = r[(2, 1)].hypot(r[(2, 2)]);
    let theta = (-r[(2, 0)]).atan2(ct);
    if ct > GIMBAL_EPS {
        let phi = r[(2, 1)].atan2(r[(2, 2)]);
        let psi = r[(1, 0)].atan2(r[(0, 0)]);
        Vector3::new(phi, theta, psi)
    } else {
        // phi = 0: r01 = -sin(psi), r11 = cos(psi) for either sign of theta.
        Vector3::new(0.0, theta, (-r[(0, 1)]).atan2(r[(1, 1)]))
    }
}

/// `E(v)` with `v_dot = E(v) * B_omega` (body angular velocity). `None` at gimbal lock.
pub fn rpy_rate_matrix(v: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let (sf, cf) = v.x.sin_cos();
    let (st, ct) = v.y.sin_cos();
    if ct.abs() <= GIMBAL_EPS {
        return None;
    }
    let tt = st / ct;
    Some(Matrix3::new(
        1.0,
        sf * tt,
        cf * tt,
        0.0,
        cf,
        -sf,
        0.0,
        sf / ct,
        cf / ct,
    ))
}

/// `E(v)^-1` with `B_omega = E(v)^-1 * v_dot`; defined everywhere.
pub fn rpy_rate_matrix_inverse(v: &Vector3<f64>) -> Matrix3<f64> {
    let (sf, cf) = v.x.sin_cos();
    let (st, ct) = v.y.sin_cos();
    Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
}

/// `T(v)` with `W_omega = T(v) * v_dot` (world angular velocity); `T = R E^-1`.
pub fn world_rate_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    let (st, ct) = v.y.sin_cos();
    let (sp, cp) = v.z.sin_cos();
    // Columns: Rz Ry e1 (roll axis), Rz e2 (pitch axis), e3 (yaw axis).
    Matrix3::new(cp * ct, -sp, 0.0, sp * ct, cp, 0.0, -st, 0.0, 1.0)
}

/// `T(v)^-1` with `v_dot = T(v)^-1 * W_omega`. `None` at gimbal lock.
pub fn world_rate_matrix_inverse(v: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let (st, ct) = v.y.sin_cos();
    let (sp, cp) = v.z.sin_cos();
    if ct.abs() <= GIMBAL_EPS {
        return None;
    }
    let tt = st / ct;
    Some(Matrix3::new(
        cp / ct,
        sp / ct,
        0.0,
        -sp,
        cp,
        0.0,
        cp * tt,
        sp * tt,
        1.0,
    ))
}

/// `v_dot = E(v) * B_omega`. `None` at gimbal lock.
pub fn rpy_rates_from_body_rates(
    v: &Vector3<f64>,
    body_omega: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    rpy_rate_matrix(v).map(|e| e * body_omega)
}

/// `B_omega = E(v)^-1 * v_dot`.
pub fn body_rates_from_rpy_rates(v: &Vector3<f64>, v_dot: &Vector3<f64>) -> Vector3<f64> {
    rpy_rate_matrix_inverse(v) * v_dot
}

/// `v_dot = T(v)^-1 * W_omega`. `None` at gimbal lock.
pub fn rpy_rates_from_world_rates(
    v: &Vector3<f64>,
    world_omega: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    world_rate_matrix_inverse(v).map(|t| t * world_omega)
}

/// `W_omega = T(v) * v_dot` (4.1.1: operator's rpy rates to the world angular velocity).
pub fn world_rates_from_rpy_rates(v: &Vector3<f64>, v_dot: &Vector3<f64>) -> Vector3<f64> {
    world_rate_matrix(v) * v_dot
}

/// World angular acceleration `W_omega_dot = T(v) v_ddot + T_dot(v, v_dot) v_dot`.
pub fn world_acceleration_from_rpy(
    v: &Vector3<f64>,
    v_dot: &Vector3<f64>,
    v_ddot: &Vector3<f64>,
) -> Vector3<f64> {
    let (st, ct) = v.y.sin_cos();
    let (sp, cp) = v.z.sin_cos();
    let (phi_d, theta_d, psi_d) = (v_dot.x, v_dot.y, v_dot.z);
    // Time derivatives of the roll and pitch columns of T (the yaw column is constant).
    let roll_col_dot = Vector3::new(
        -sp * ct * psi_d - cp * st * theta_d,
        cp * ct * psi_d - sp * st * theta_d,
        -ct * theta_d,
    );
    let pitch_col_dot = Vector3::new(-cp * psi_d, -sp * psi_d, 0.0);
    world_rate_matrix(v) * v_ddot + roll_col_dot * phi_d + pitch_col_dot * theta_d
}

/// Rotation matrix `exp([phi]x)` of the rotation vector `phi` (axis times angle, rad).
pub fn rotation_exp(phi: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*phi).into_inner()
}

/// Rotation vector `phi` (angle in `[0, pi]` times unit axis) with `exp([phi]x) = r`.
/// Accurate for small angles (no `acos`). `r` must be a rotation matrix.
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    let w = q.scalar();
    let v = q.vector().into_owned();
    let vn = v.norm();
    if vn == 0.0 {
        return Vector3::zeros();
    }
    // q and -q are the same rotation: pick w >= 0 so the angle is in [0, pi].
    let sign = if w < 0.0 { -1.0 } else { 1.0 };
    v * (sign * 2.0 * vn.atan2(w.abs()) / vn)
}

/// Wraps an angle into `[-pi, pi)`.
pub fn wrap_angle(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rx(a: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), a).into_inner()
    }
    fn ry(a: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), a).into_inner()
    }
    fn rz(a: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), a).into_inner()
    }

    #[test]
    fn rpy_is_zyx_product() {
        let v = Vector3::new(0.3, -0.7, 2.1);
        let expected = rz(v.z) * ry(v.y) * rx(v.x);
        assert!((rotation_from_rpy(&v) - expected).norm() < 1e-14);
    }

    #[test]
    fn positive_roll_tilts_body_z_toward_minus_y() {
        // Right-handed roll about x turns z toward -y: the fact the tilt law of 4.3.2 relies on.
        let z_body = rotation_from_rpy(&Vector3::new(0.2, 0.0, 0.0)) * Vector3::z();
        assert!(z_body.y < -0.19 && z_body.x.abs() < 1e-15);
        let z_body = rotation_from_rpy(&Vector3::new(0.0, 0.2, 0.0)) * Vector3::z();
        assert!(z_body.x > 0.19 && z_body.y.abs() < 1e-15);
    }

    #[test]
    fn gimbal_lock_is_resolved_with_zero_roll() {
        let v = Vector3::new(0.4, std::f64::consts::FRAC_PI_2, 1.0);
        let r = rotation_from_rpy(&v);
        let w = rpy_from_rotation(&r);
        assert_eq!(w.x, 0.0);
        assert!((rotation_from_rpy(&w) - r).norm() < 1e-9);
        assert!(rpy_rate_matrix(&v).is_none());
        assert!(world_rate_matrix_inverse(&v).is_none());
    }

    #[test]
    fn rate_matrices_are_mutual_inverses_and_t_is_r_e_inverse() {
        let v = Vector3::new(-0.4, 0.9, -2.5);
        let e = rpy_rate_matrix(&v).unwrap();
        assert!((e * rpy_rate_matrix_inverse(&v) - Matrix3::identity()).norm() < 1e-13);
        let t = world_rate_matrix(&v);
        assert!((t - rotation_from_rpy(&v) * rpy_rate_matrix_inverse(&v)).norm() < 1e-14);
        assert!((t * world_rate_matrix_inverse(&v).unwrap() - Matrix3::identity()).norm() < 1e-13);
    }

    #[test]
    fn log_of_small_rotation_keeps_precision() {
        let phi = Vector3::new(3e-9, -1e-9, 2e-9);
        let got = rotation_log(&rotation_exp(&phi));
        assert!((got - phi).norm() < 1e-22 + 1e-7 * phi.norm());
    }

    #[test]
    fn log_near_pi_and_exp_round_trip() {
        for phi in [
            Vector3::new(0.0, 0.0, 3.1),
            Vector3::new(1.0, -2.0, 0.5).normalize() * 3.1,
            Vector3::new(0.2, 0.1, -0.3),
        ] {
            let got = rotation_log(&rotation_exp(&phi));
            assert!((got - phi).norm() < 1e-9, "{phi:?} -> {got:?}");
        }
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_angle(-0.3) + 0.3).abs() < 1e-15);
        assert!((wrap_angle(2.0 * PI - 0.2) + 0.2).abs() < 1e-12);
    }
}
