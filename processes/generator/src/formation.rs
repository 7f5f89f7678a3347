//! The desired formation N_des (section 4.1.1, Eq. 26) of a session config.
//!
//! Elevation `P_eta` and azimuth `P_alpha` are given in the payload frame F_P (degrees in the
//! file, radians here); the world direction is `n_i = R P_n_i`. Attachment points `P_b_i` are in
//! F_P (m), lengths in m. The geometry itself is [`acts_model::Formation`].

use acts_config::Config;
pub use acts_model::formation::{Formation, FormationCable};

/// How far (rad) the operator's squeeze can offset every elevation alike, down and up,
/// before one cable of `elevations` reaches `eta_min` or `eta_max` (rad): the range of the
/// generator's elevation shapers and of the route planner's squeeze offsets.
pub fn squeeze_range(elevations: &[f64], eta_min: f64, eta_max: f64) -> (f64, f64) {
    let (lo, hi) = elevations
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| {
            (a.min(e), b.max(e))
        });
    ((lo - eta_min).max(0.0), (eta_max - hi).max(0.0))
}

/// The config's formation (its first [`acts_model::MAX_CABLES`] cables).
pub fn from_config(cfg: &Config) -> Formation {
    Formation::from(&cfg.system.formation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_model::{rotation_from_rpy, wrench_matrix};
    use nalgebra::Vector3;

    #[test]
    fn default_formation_keeps_uavs_apart_and_is_well_conditioned() {
        let cfg = Config::default();
        let f = from_config(&cfg);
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
        let f = from_config(&Config::default());
        for i in 0..f.m {
            let el: f64 = if i % 2 == 0 { 38.0 } else { 42.0 };
            assert!((f.pn_des[i].z - el.to_radians().sin()).abs() < 1e-12);
        }
    }
}
