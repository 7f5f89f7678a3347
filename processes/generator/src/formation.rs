//! The desired formation N_des (section 4.1.1, Eq. 26).
//!
//! Elevation `P_eta` and azimuth `P_alpha` are given in the payload frame F_P; the world
//! direction is `n_i = R P_n_i`. Attachment points `P_b_i` are in F_P (m), lengths in m.

use acts_config::Config;
use acts_model::{MAX_CABLES, direction_from_angles};
use nalgebra::{Matrix3, Vector3};

/// Geometry of the formation, as the config gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    pub m: usize,
    /// Attachment points in the payload frame.
    pub pb: [Vector3<f64>; MAX_CABLES],
    pub rho: [f64; MAX_CABLES],
    /// Desired directions in the payload frame (Eq. 26).
    pub pn_des: [Vector3<f64>; MAX_CABLES],
    pub elevation: [f64; MAX_CABLES],
    pub azimuth: [f64; MAX_CABLES],
}

impl Formation {
    pub fn from_config(cfg: &Config) -> Self {
        let f = &cfg.system.formation;
        let m = f.count().min(MAX_CABLES);
        let mut out = Self {
            m,
            pb: [Vector3::zeros(); MAX_CABLES],
            rho: [0.0; MAX_CABLES],
            pn_des: [Vector3::zeros(); MAX_CABLES],
            elevation: [0.0; MAX_CABLES],
            azimuth: [0.0; MAX_CABLES],
        };
        for i in 0..m {
            out.pb[i] = Vector3::from(f.attachments[i]);
            out.rho[i] = f.cable_length_of(i);
            out.elevation[i] = f.elevation_of(i);
            out.azimuth[i] = f.azimuth_of(i);
            out.pn_des[i] = direction_from_angles(out.elevation[i], out.azimuth[i]);
        }
        out
    }

    /// N_des in the world frame for payload rotation `r`.
    pub fn n_des_world(&self, r: &Matrix3<f64>) -> [Vector3<f64>; MAX_CABLES] {
        let mut n = [Vector3::zeros(); MAX_CABLES];
        for i in 0..self.m {
            n[i] = r * self.pn_des[i];
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_model::{rotation_from_rpy, wrench_matrix};

    #[test]
    fn default_formation_keeps_uavs_apart_and_is_well_conditioned() {
        let cfg = Config::default();
        let f = Formation::from_config(&cfg);
        assert_eq!(f.m, 8);
        let r = rotation_from_rpy(&Vector3::zeros());
        let n = f.n_des_world(&r);
        let a: Vec<Vector3<f64>> = (0..f.m).map(|i| f.pb[i] + n[i] * f.rho[i]).collect();
        let mut closest = f64::INFINITY;
        for i in 0..f.m {
            for j in i + 1..f.m {
                closest = closest.min((a[i] - a[j]).norm());
            }
        }
        assert!(closest >= 1.0, "UAVs only {closest:.3} m apart");
        // Full rank with a moderate condition number: every wrench direction is reachable.
        let b: Vec<Vector3<f64>> = (0..f.m).map(|i| f.pb[i]).collect();
        let w = wrench_matrix(&n[..f.m], &b).unwrap();
        let sv = w.columns(0, f.m).into_owned().singular_values();
        let cond = sv.max() / sv.min();
        assert!(sv.min() > 0.05, "smallest singular value {}", sv.min());
        assert!(cond < 30.0, "condition number {cond:.1}");
    }

    #[test]
    fn nominal_elevations_alternate_38_and_42_degrees_up() {
        let f = Formation::from_config(&Config::default());
        for i in 0..f.m {
            let el: f64 = if i % 2 == 0 { 38.0 } else { 42.0 };
            assert!((f.pn_des[i].z - el.to_radians().sin()).abs() < 1e-12);
        }
    }
}
