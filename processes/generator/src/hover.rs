//! The hover reference: x_ref held, N_ref = N_des, chi_ref from Eq. 2, all rates zero.

use acts_model::{Formation, Hover};
use acts_shm_types::Reference;
use nalgebra::Vector3;

#[derive(Debug, Clone)]
pub struct HoverReference {
    formation: Formation,
    position: Vector3<f64>,
    rpy: Vector3<f64>,
    hover: Hover,
}

impl HoverReference {
    pub fn new(formation: Formation, position: Vector3<f64>, rpy: Vector3<f64>) -> Self {
        let hover = formation.hover(&position, &rpy);
        Self {
            formation,
            position,
            rpy,
            hover,
        }
    }

    pub fn anchors(&self) -> &[Vector3<f64>] {
        self.hover.anchors()
    }

    pub fn directions(&self) -> &[Vector3<f64>] {
        self.hover.directions()
    }

    pub fn formation(&self) -> &Formation {
        &self.formation
    }

    /// Writes the reference into a (zeroed) sample.
    pub fn fill(&self, out: &mut Reference) {
        let m = self.formation.m;
        out.count = m as u32;
        out.position = self.position.into();
        out.rpy = self.rpy.into();
        out.velocity = [0.0; 3];
        out.angular_velocity = [0.0; 3];
        out.acceleration = [0.0; 3];
        out.angular_acceleration = [0.0; 3];
        for i in 0..m {
            out.anchor[i] = self.hover.anchors()[i].into();
            out.anchor_velocity[i] = [0.0; 3];
            out.anchor_acceleration[i] = [0.0; 3];
            out.cable_direction[i] = self.hover.directions()[i].into();
            out.diag.elevation_des[i] = self.formation.elevation[i];
            out.diag.elevation_ref[i] = self.formation.elevation[i];
            out.diag.azimuth_des[i] = self.formation.azimuth[i];
            out.diag.azimuth_ref[i] = self.formation.azimuth[i];
        }
        out.diag.dib_ratio_trn = 1.0;
        out.diag.dib_ratio_rot = 1.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::from_config;
    use acts_config::Config;
    use acts_model::rotation_from_rpy;

    #[test]
    fn anchors_close_the_loop_of_eq_1() {
        let cfg = Config::default();
        let f = from_config(&cfg);
        let rpy = Vector3::new(0.05, -0.03, 0.4);
        let p = Vector3::new(1.0, -2.0, 4.0);
        let h = HoverReference::new(f.clone(), p, rpy);
        let r = rotation_from_rpy(&rpy);
        for i in 0..f.m {
            let l = h.anchors()[i] - p - r * f.pb[i];
            assert!((l.norm() - f.rho[i]).abs() < 1e-12);
            assert!((l / f.rho[i] - h.directions()[i]).norm() < 1e-12);
        }
        let mut out = Reference::default();
        h.fill(&mut out);
        assert_eq!(out.count, 8);
        assert_eq!(out.anchor_velocity, [[0.0; 3]; 16]);
    }
}
