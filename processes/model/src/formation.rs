//! The desired formation `N_des` (section 4.1.1, Eq. 26) and the hover configuration it gives.
//!
//! Frames: attachment points `P_b_i` and desired directions `P_n_i` are in the payload frame
//! F_P; elevation `P_eta_i` (rad, positive up from the payload's xy plane) and azimuth
//! `P_alpha_i` (rad, from the payload's +x toward +y) define `P_n_i` by
//! [`direction_from_angles`]. The world direction is `n_i = R P_n_i`. Lengths in m.

use crate::{MAX_CABLES, PerCable, anchor_positions, direction_from_angles, rotation_from_rpy};
use nalgebra::{Matrix3, Vector3};

/// One cable of a formation, as a scenario describes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationCable {
    /// Attachment point `P_b_i` in F_P (m).
    pub attachment: Vector3<f64>,
    /// Cable length `rho_i` (m).
    pub length: f64,
    /// Desired elevation `P_eta_i` (rad).
    pub elevation: f64,
    /// Desired azimuth `P_alpha_i` (rad).
    pub azimuth: f64,
}

/// Geometry of the formation: `m` cables, entries `m..` zero.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    /// Number of cables.
    pub m: usize,
    /// Attachment points in the payload frame (m).
    pub pb: PerCable<Vector3<f64>>,
    /// Cable lengths (m).
    pub rho: PerCable<f64>,
    /// Desired directions in the payload frame (Eq. 26).
    pub pn_des: PerCable<Vector3<f64>>,
    /// Desired elevations (rad).
    pub elevation: PerCable<f64>,
    /// Desired azimuths (rad).
    pub azimuth: PerCable<f64>,
}

impl Formation {
    /// The formation of the given cables; cables past [`MAX_CABLES`] are ignored.
    pub fn from_cables(cables: impl IntoIterator<Item = FormationCable>) -> Self {
        let mut out = Self {
            m: 0,
            pb: [Vector3::zeros(); MAX_CABLES],
            rho: [0.0; MAX_CABLES],
            pn_des: [Vector3::zeros(); MAX_CABLES],
            elevation: [0.0; MAX_CABLES],
            azimuth: [0.0; MAX_CABLES],
        };
        for (i, c) in cables.into_iter().take(MAX_CABLES).enumerate() {
            out.pb[i] = c.attachment;
            out.rho[i] = c.length;
            out.elevation[i] = c.elevation;
            out.azimuth[i] = c.azimuth;
            out.pn_des[i] = direction_from_angles(c.elevation, c.azimuth);
            out.m = i + 1;
        }
        out
    }

    /// `N_des` in the world frame for payload rotation `r`.
    pub fn n_des_world(&self, r: &Matrix3<f64>) -> PerCable<Vector3<f64>> {
        let mut n = [Vector3::zeros(); MAX_CABLES];
        for i in 0..self.m {
            n[i] = r * self.pn_des[i];
        }
        n
    }

    /// The hover configuration at payload position `position` (m, world) and roll-pitch-yaw
    /// `rpy` (rad): cables along `N_des`, anchors from Eq. 1.
    pub fn hover(&self, position: &Vector3<f64>, rpy: &Vector3<f64>) -> Hover {
        let m = self.m;
        let r = rotation_from_rpy(rpy);
        let n = self.n_des_world(&r);
        // Slices of length m <= MAX_CABLES: anchor_positions cannot fail here.
        let anchors = anchor_positions(position, &r, &self.pb[..m], &n[..m], &self.rho[..m])
            .unwrap_or([Vector3::zeros(); MAX_CABLES]);
        let mut b = [Vector3::zeros(); MAX_CABLES];
        for i in 0..m {
            b[i] = r * self.pb[i];
        }
        Hover {
            m,
            anchors,
            directions: n,
            attachments: b,
        }
    }
}

/// A formation held at rest: world-frame anchors, cable directions and attachment offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Hover {
    m: usize,
    anchors: PerCable<Vector3<f64>>,
    directions: PerCable<Vector3<f64>>,
    attachments: PerCable<Vector3<f64>>,
}

impl Hover {
    /// Anchor positions `A_i` (m, world).
    pub fn anchors(&self) -> &[Vector3<f64>] {
        &self.anchors[..self.m]
    }

    /// Cable directions `n_i` (world, unit).
    pub fn directions(&self) -> &[Vector3<f64>] {
        &self.directions[..self.m]
    }

    /// Attachment offsets `b_i = R P_b_i` from the payload's centre of mass (m, world axes).
    pub fn attachments(&self) -> &[Vector3<f64>] {
        &self.attachments[..self.m]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_anchors_close_the_loop_of_eq_1() {
        let f = Formation::from_cables((0..5).map(|i| FormationCable {
            attachment: Vector3::new(0.3 * i as f64, -0.1, 0.1),
            length: 1.0 + 0.1 * i as f64,
            elevation: 0.7,
            azimuth: 1.2 * i as f64,
        }));
        assert_eq!(f.m, 5);
        let rpy = Vector3::new(0.05, -0.03, 0.4);
        let p = Vector3::new(1.0, -2.0, 4.0);
        let h = f.hover(&p, &rpy);
        let r = rotation_from_rpy(&rpy);
        for i in 0..f.m {
            let l = h.anchors()[i] - p - h.attachments()[i];
            assert!((h.attachments()[i] - r * f.pb[i]).norm() < 1e-15);
            assert!((l.norm() - f.rho[i]).abs() < 1e-12);
            assert!((l / f.rho[i] - h.directions()[i]).norm() < 1e-12);
        }
    }
}
