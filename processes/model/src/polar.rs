//! Polar coordinates of a cable direction (Eq. 26) and their time derivatives (for Eq. 30).
//!
//! `n = (cos(eta) cos(alpha), cos(eta) sin(alpha), sin(eta))`: elevation `eta` in
//! `[-pi/2, pi/2]` above the xy plane, azimuth `alpha` in `(-pi, pi]` from +x toward +y.
//! The functions are frame-agnostic: pass `P_n = P_R_W n` for the payload-frame angles of
//! Eq. 26, or the world-frame `n` for the world angles of 4.2.1. Rates in rad/s, rad/s^2.
//! The azimuth and its rates are undefined for a vertical cable: those functions return `None`.

use nalgebra::Vector3;

/// Below this horizontal norm `sqrt(n_x^2 + n_y^2)` the azimuth is undefined.
pub const VERTICAL_EPS: f64 = 1e-9;

/// Unit cable direction from elevation and azimuth (Eq. 26).
pub fn direction_from_angles(elevation: f64, azimuth: f64) -> Vector3<f64> {
    let (se, ce) = elevation.sin_cos();
    let (sa, ca) = azimuth.sin_cos();
    Vector3::new(ce * ca, ce * sa, se)
}

/// `(elevation, azimuth)` of a direction (need not be unit). A vertical `n` gives azimuth 0.
pub fn angles_from_direction(n: &Vector3<f64>) -> (f64, f64) {
    let h = n.x.hypot(n.y);
    let elevation = n.z.atan2(h);
    let azimuth = if h > VERTICAL_EPS {
        n.y.atan2(n.x)
    } else {
        0.0
    };
    (elevation, azimuth)
}

/// Elevation, azimuth and their first and second time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolarRates {
    /// Elevation `eta` (rad).
    pub elevation: f64,
    /// Azimuth `alpha` (rad).
    pub azimuth: f64,
    /// `eta_dot` (rad/s).
    pub elevation_rate: f64,
    /// `alpha_dot` (rad/s).
    pub azimuth_rate: f64,
    /// `eta_ddot` (rad/s^2).
    pub elevation_acc: f64,
    /// `alpha_ddot` (rad/s^2).
    pub azimuth_acc: f64,
}

/// `(eta_dot, alpha_dot)` from `n` and `n_dot`. `None` for a vertical cable.
pub fn angle_rates(n: &Vector3<f64>, n_dot: &Vector3<f64>) -> Option<(f64, f64)> {
    polar_kinematics(n, n_dot, &Vector3::zeros()).map(|r| (r.elevation_rate, r.azimuth_rate))
}

/// Angles and their derivatives from `n`, `n_dot`, `n_ddot`. `None` for a vertical cable.
///
/// Both angles are `atan2(y, x)` of a pair: `(n_y, n_x)` for the azimuth, `(n_z, h)` with
/// `h = |n_xy|` for the elevation, so `theta_dot = (x y' - y x') / D` and
/// `theta_ddot = ((x y'' - y x'') D - (x y' - y x') D') / D^2`, `D = x^2 + y^2`.
pub fn polar_kinematics(
    n: &Vector3<f64>,
    n_dot: &Vector3<f64>,
    n_ddot: &Vector3<f64>,
) -> Option<PolarRates> {
    let h = n.x.hypot(n.y);
    if h.is_nan() || h <= VERTICAL_EPS {
        return None;
    }
    let hxy_dot = n.x * n_dot.x + n.y * n_dot.y;
    let h_dot = hxy_dot / h;
    let h_ddot = (n_dot.x * n_dot.x + n_dot.y * n_dot.y + n.x * n_ddot.x + n.y * n_ddot.y
        - h_dot * h_dot)
        / h;
    let (alpha_dot, alpha_ddot) = atan2_derivatives(n.x, n.y, n_dot.x, n_dot.y, n_ddot.x, n_ddot.y);
    let (eta_dot, eta_ddot) = atan2_derivatives(h, n.z, h_dot, n_dot.z, h_ddot, n_ddot.z);
    let (elevation, azimuth) = angles_from_direction(n);
    Some(PolarRates {
        elevation,
        azimuth,
        elevation_rate: eta_dot,
        azimuth_rate: alpha_dot,
        elevation_acc: eta_ddot,
        azimuth_acc: alpha_ddot,
    })
}

/// First and second derivatives of `atan2(y, x)` along a curve `(x, y)(t)`.
fn atan2_derivatives(x: f64, y: f64, xd: f64, yd: f64, xdd: f64, ydd: f64) -> (f64, f64) {
    let d = x * x + y * y;
    let num = x * yd - y * xd;
    let num_dot = x * ydd - y * xdd;
    let d_dot = 2.0 * (x * xd + y * yd);
    (num / d, (num_dot * d - num * d_dot) / (d * d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_cable_at_40_degrees() {
        let n = direction_from_angles(40f64.to_radians(), 0.0);
        assert!((n - Vector3::new(0.766_044_443, 0.0, 0.642_787_610)).norm() < 1e-9);
        assert!((n.norm() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn vertical_cable_has_no_azimuth_rate() {
        let n = Vector3::z();
        assert_eq!(
            angles_from_direction(&n),
            (std::f64::consts::FRAC_PI_2, 0.0)
        );
        assert!(angle_rates(&n, &Vector3::x()).is_none());
    }

    #[test]
    fn rotation_about_vertical_changes_only_azimuth() {
        // omega = w e3 gives n_dot = e3 x n: pure azimuth rate w (the k_alpha e3 term of Eq. 30).
        let n = direction_from_angles(0.6, 1.1);
        let w = 0.7;
        let omega = Vector3::new(0.0, 0.0, w);
        let n_dot = omega.cross(&n);
        let n_ddot = omega.cross(&n_dot);
        let r = polar_kinematics(&n, &n_dot, &n_ddot).unwrap();
        assert!((r.azimuth_rate - w).abs() < 1e-14);
        assert!(r.elevation_rate.abs() < 1e-14);
        assert!(r.elevation_acc.abs() < 1e-13 && r.azimuth_acc.abs() < 1e-13);
    }
}
