//! Cable geometry: where a cable is attached on the payload and how long it is. Payload frame
//! F_P, metres.

use nalgebra::Vector3;

/// One cable: attachment point on the payload and length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableParams {
    /// Attachment point P_b_i in the payload frame F_P (m).
    pub attachment: Vector3<f64>,
    /// Cable length rho_i (m): the rope's maximum anchor distance.
    pub length: f64,
}

impl CableParams {
    /// m cables attached on a circle of `radius` at height `height` in F_P, at azimuths
    /// 2 pi i / m (i = 0..m), all of the same `length`.
    pub fn ring(m: usize, radius: f64, height: f64, length: f64) -> Vec<CableParams> {
        (0..m)
            .map(|i| {
                let a = core::f64::consts::TAU * i as f64 / m as f64;
                CableParams {
                    attachment: Vector3::new(radius * a.cos(), radius * a.sin(), height),
                    length,
                }
            })
            .collect()
    }
}
