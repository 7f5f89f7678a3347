//! Properties of the polar coordinates of a cable (Eq. 26) and their derivatives.

use crate::common;

use acts_model::{angle_rates, angles_from_direction, direction_from_angles, polar_kinematics};
use common::config;
use proptest::prelude::*;

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn eq_26_round_trip(eta in -1.5..1.5f64, alpha in -3.1..3.1f64) {
        let n = direction_from_angles(eta, alpha);
        prop_assert!((n.norm() - 1.0).abs() < 1e-15);
        let (e, a) = angles_from_direction(&n);
        prop_assert!((e - eta).abs() < 1e-12 && (a - alpha).abs() < 1e-12);
        // Scaling does not change the angles.
        let (e, a) = angles_from_direction(&(n * 3.7));
        prop_assert!((e - eta).abs() < 1e-12 && (a - alpha).abs() < 1e-12);
    }

    #[test]
    fn rates_match_finite_differences(
        eta in -1.3..1.3f64, alpha in -3.0..3.0f64,
        eta_d in -1.0..1.0f64, alpha_d in -1.0..1.0f64,
        eta_dd in -2.0..2.0f64, alpha_dd in -2.0..2.0f64,
    ) {
        // n(t) from angles moving with constant second derivatives; derivatives of n by
        // central differences, then back to the angle rates.
        let n_at = |t: f64| direction_from_angles(
            eta + eta_d * t + 0.5 * eta_dd * t * t,
            alpha + alpha_d * t + 0.5 * alpha_dd * t * t,
        );
        let h = 1e-4;
        let (nm, n0, np) = (n_at(-h), n_at(0.0), n_at(h));
        let n_dot = (np - nm) / (2.0 * h);
        let n_ddot = (np - n0 * 2.0 + nm) / (h * h);
        let r = polar_kinematics(&n0, &n_dot, &n_ddot).unwrap();
        prop_assert!((r.elevation - eta).abs() < 1e-12);
        prop_assert!((r.azimuth - alpha).abs() < 1e-12);
        prop_assert!((r.elevation_rate - eta_d).abs() < 1e-6);
        prop_assert!((r.azimuth_rate - alpha_d).abs() < 1e-6);
        prop_assert!((r.elevation_acc - eta_dd).abs() < 1e-4);
        prop_assert!((r.azimuth_acc - alpha_dd).abs() < 1e-4);
        let (ed, ad) = angle_rates(&n0, &n_dot).unwrap();
        prop_assert!((ed - r.elevation_rate).abs() < 1e-14 && (ad - r.azimuth_rate).abs() < 1e-14);
    }
}
