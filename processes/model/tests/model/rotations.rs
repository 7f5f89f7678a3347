//! Properties of the rotation helpers: rpy round trips, rate maps E(v) and T(v) by finite
//! differences, exp/log.

use crate::common;

use acts_model::{
    body_rates_from_rpy_rates, rotation_exp, rotation_from_rpy, rotation_log, rpy_from_rotation,
    rpy_rates_from_body_rates, rpy_rates_from_world_rates, skew, world_acceleration_from_rpy,
    world_rates_from_rpy_rates,
};
use common::{config, rotation, rpy, vec3};
use nalgebra::Matrix3;
use proptest::prelude::*;

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn skew_is_the_cross_product(v in vec3(3.0), w in vec3(3.0)) {
        prop_assert!((skew(&v) * w - v.cross(&w)).norm() < 1e-14);
        prop_assert!((skew(&v) + skew(&v).transpose()).norm() == 0.0);
    }

    #[test]
    fn rpy_round_trip(v in rpy()) {
        let r = rotation_from_rpy(&v);
        prop_assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-14);
        prop_assert!((rpy_from_rotation(&r) - v).norm() < 1e-12);
    }

    #[test]
    fn rotation_round_trip(r in rotation()) {
        prop_assert!((rotation_from_rpy(&rpy_from_rotation(&r)) - r).norm() < 1e-13);
    }

    #[test]
    fn e_matrix_matches_finite_differences(v in rpy(), w in vec3(2.0)) {
        // Body rates: R(t) = R(v) exp(t [w]x), so v_dot(0) = E(v) w.
        let r = rotation_from_rpy(&v);
        let h = 1e-6;
        let vp = rpy_from_rotation(&(r * rotation_exp(&(w * h))));
        let vm = rpy_from_rotation(&(r * rotation_exp(&(w * -h))));
        let v_dot_fd = (vp - vm) / (2.0 * h);
        let v_dot = rpy_rates_from_body_rates(&v, &w).unwrap();
        prop_assert!((v_dot - v_dot_fd).norm() < 1e-6 * (1.0 + v_dot.norm()));
        prop_assert!((body_rates_from_rpy_rates(&v, &v_dot) - w).norm() < 1e-12 * (1.0 + v_dot.norm()));
    }

    #[test]
    fn t_matrix_matches_finite_differences(v in rpy(), w in vec3(2.0)) {
        // World rates: R(t) = exp(t [w]x) R(v), so v_dot(0) = T(v)^-1 w.
        let r = rotation_from_rpy(&v);
        let h = 1e-6;
        let vp = rpy_from_rotation(&(rotation_exp(&(w * h)) * r));
        let vm = rpy_from_rotation(&(rotation_exp(&(w * -h)) * r));
        let v_dot_fd = (vp - vm) / (2.0 * h);
        let v_dot = rpy_rates_from_world_rates(&v, &w).unwrap();
        prop_assert!((v_dot - v_dot_fd).norm() < 1e-6 * (1.0 + v_dot.norm()));
        prop_assert!((world_rates_from_rpy_rates(&v, &v_dot) - w).norm() < 1e-12 * (1.0 + v_dot.norm()));
    }

    #[test]
    fn world_angular_acceleration_matches_finite_differences(
        v in rpy(), v_dot in vec3(1.5), v_ddot in vec3(2.0)
    ) {
        let h = 1e-5;
        let at = |t: f64| {
            let vt = v + v_dot * t + v_ddot * (0.5 * t * t);
            world_rates_from_rpy_rates(&vt, &(v_dot + v_ddot * t))
        };
        let fd = (at(h) - at(-h)) / (2.0 * h);
        let got = world_acceleration_from_rpy(&v, &v_dot, &v_ddot);
        prop_assert!((got - fd).norm() < 1e-6 * (1.0 + got.norm()));
    }

    #[test]
    fn exp_log_round_trip(axis in common::unit(), angle in 0.0..3.1f64) {
        let phi = axis * angle;
        let r = rotation_exp(&phi);
        prop_assert!((rotation_log(&r) - phi).norm() < 1e-10);
        // The world-frame error of the task-space controller: log(exp(e) R) R^T = e.
        let base = rotation_from_rpy(&nalgebra::Vector3::new(0.3, -0.5, 1.2));
        prop_assert!((rotation_log(&(r * base * base.transpose())) - phi).norm() < 1e-10);
    }
}
