//! `[system]`: the payload, the UAVs and the formation that joins them (section 5).
//!
//! Masses in kg, lengths in m, inertia in kg m^2, thrust in N, torque in N m. Formation angles
//! are in degrees in the file; the `*_of` accessors return radians. The number of attachments is
//! the number of UAVs (cables), at most [`MAX_UAVS`].

use crate::MAX_UAVS;
use crate::error::{Check, all_finite, all_positive, invalid, positive};
use serde::{Deserialize, Serialize};

/// Fewest cables that still control the payload's 6-DoF pose.
pub const MIN_UAVS: usize = 6;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct System {
    pub payload: Payload,
    pub uav: Uav,
    pub formation: Formation,
}

impl System {
    pub fn validate(&self) -> Check {
        self.payload.validate()?;
        self.uav.validate()?;
        self.formation.validate()
    }
}

/// Box payload of uniform density (section 5).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Payload {
    pub mass: f64,
    /// Box edge lengths (m).
    pub size: [f64; 3],
}

impl Default for Payload {
    fn default() -> Self {
        Self {
            mass: 1.5,
            size: [0.6, 0.6, 0.2],
        }
    }
}

impl Payload {
    /// Principal inertia of a uniform box about its centre (kg m^2).
    pub fn inertia(&self) -> [f64; 3] {
        let [a, b, c] = self.size;
        let k = self.mass / 12.0;
        [
            k * (b * b + c * c),
            k * (a * a + c * c),
            k * (a * a + b * b),
        ]
    }

    pub fn validate(&self) -> Check {
        positive("system.payload.mass", self.mass)?;
        all_positive("system.payload.size", &self.size)
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Uav {
    pub mass: f64,
    /// True principal inertia (the plant's), section 5.
    pub inertia: [f64; 3],
    /// The controller's, slightly wrong, inertia (section 5).
    pub controller_inertia: [f64; 3],
    /// Cable anchor in the UAV body frame: below the centre of mass, as in Fig. 9a.
    pub anchor_offset: [f64; 3],
    /// Collective thrust limit (N).
    pub thrust_max: f64,
    /// Body torque limit per axis (N m).
    pub torque_max: f64,
    /// Radius of the sphere that stands for the UAV in clearance checks (m).
    pub radius: f64,
}

impl Default for Uav {
    fn default() -> Self {
        Self {
            mass: 0.7368,
            inertia: [0.005095, 0.005217, 0.009955],
            controller_inertia: [0.005131, 0.005185, 0.009955],
            anchor_offset: [0.0, 0.0, -0.05],
            thrust_max: 20.0,
            torque_max: 0.5,
            radius: 0.25,
        }
    }
}

impl Uav {
    pub fn validate(&self) -> Check {
        positive("system.uav.mass", self.mass)?;
        all_positive("system.uav.inertia", &self.inertia)?;
        all_positive("system.uav.controller_inertia", &self.controller_inertia)?;
        all_finite("system.uav.anchor_offset", &self.anchor_offset)?;
        positive("system.uav.torque_max", self.torque_max)?;
        positive("system.uav.radius", self.radius)?;
        positive("system.uav.thrust_max", self.thrust_max)?;
        let weight = self.mass * 9.81;
        if self.thrust_max <= weight {
            return Err(invalid(
                "system.uav.thrust_max",
                format!("{} N", self.thrust_max),
                format!("cannot lift the UAV's own weight ({weight:.3} N)"),
            ));
        }
        Ok(())
    }
}

/// Desired formation N_des in the payload frame (Eq. 26) and where the cables attach.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Formation {
    /// Attachment points P_b_i in the payload frame (m); their number is the number of UAVs.
    pub attachments: Vec<[f64; 3]>,
    /// Cable lengths rho_i (m); one value applies to all cables.
    pub cable_length: Vec<f64>,
    /// Elevation P_eta_i (deg); one value applies to all cables, or one per cable.
    pub elevation_deg: Vec<f64>,
    /// Azimuth P_alpha_i (deg), one per cable.
    pub azimuth_deg: Vec<f64>,
}

impl Default for Formation {
    fn default() -> Self {
        // 8 cables, azimuths 45 deg apart, elevations alternating 38/42 deg (UAVs >= 1.06 m
        // apart with 2 m cables). Radial cables give no yaw torque ((b_i x n_i)_z = 0 when b_i
        // and n_i point the same way), so each attachment on the top face sits 35 deg off its
        // cable's azimuth, alternately ahead and behind. The offset also decouples a lateral
        // force from the moment it makes 0.1 m above the CoM: the tension distribution stays off
        // its 0.1 N bound up to 7.4 N lateral (4.8 N at a 20 deg offset; D2 needs 5 N).
        // Condition number 8.8; the elevation split keeps crossing cables >= 1.4 cm apart.
        let pts: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let off = if i % 2 == 0 { 35.0 } else { -35.0 };
                let th = (45.0 * i as f64 + off).to_radians();
                [0.28 * th.cos(), 0.28 * th.sin(), 0.1]
            })
            .collect();
        let azimuth_deg = (0..8).map(|i| 45.0 * i as f64).collect();
        let elevation_deg = (0..8)
            .map(|i| if i % 2 == 0 { 38.0 } else { 42.0 })
            .collect();
        Self {
            attachments: pts,
            cable_length: vec![2.0],
            elevation_deg,
            azimuth_deg,
        }
    }
}

impl Formation {
    pub fn count(&self) -> usize {
        self.attachments.len()
    }
    fn per_cable(v: &[f64], i: usize) -> f64 {
        if v.len() == 1 { v[0] } else { v[i] }
    }
    pub fn cable_length_of(&self, i: usize) -> f64 {
        Self::per_cable(&self.cable_length, i)
    }
    pub fn elevation_of(&self, i: usize) -> f64 {
        Self::per_cable(&self.elevation_deg, i).to_radians()
    }
    pub fn azimuth_of(&self, i: usize) -> f64 {
        Self::per_cable(&self.azimuth_deg, i).to_radians()
    }

    /// Counts and finiteness; the elevations against `[limits]` are checked by
    /// [`Formation::validate_elevations`].
    pub fn validate(&self) -> Check {
        let m = self.count();
        let field = "system.formation.attachments";
        if m == 0 {
            return Err(invalid(field, "[]", "no cables given"));
        }
        if m > MAX_UAVS {
            return Err(invalid(
                field,
                format!("{m} cables"),
                format!("exceed the capacity of {MAX_UAVS}"),
            ));
        }
        if m < MIN_UAVS {
            return Err(invalid(
                field,
                format!("{m} cables"),
                format!("cannot control the payload's 6-DoF pose (at least {MIN_UAVS})"),
            ));
        }
        for (i, a) in self.attachments.iter().enumerate() {
            all_finite(&format!("{field}[{i}]"), a)?;
        }
        for (name, v) in [
            ("cable_length", &self.cable_length),
            ("elevation_deg", &self.elevation_deg),
        ] {
            if !(v.len() == 1 || v.len() == m) {
                return Err(invalid(
                    format!("system.formation.{name}"),
                    format!("{} values", v.len()),
                    format!("need 1 or one per cable ({m})"),
                ));
            }
        }
        if self.azimuth_deg.len() != m {
            return Err(invalid(
                "system.formation.azimuth_deg",
                format!("{} values", self.azimuth_deg.len()),
                format!("need one per cable ({m})"),
            ));
        }
        all_positive("system.formation.cable_length", &self.cable_length)?;
        all_finite("system.formation.azimuth_deg", &self.azimuth_deg)
    }

    /// Every elevation lies within `[limits.elevation_min_deg, limits.elevation_max_deg]`.
    pub fn validate_elevations(&self, limits: &crate::Limits) -> Check {
        for (i, e) in self.elevation_deg.iter().enumerate() {
            if !(limits.elevation_min_deg..=limits.elevation_max_deg).contains(e) {
                return Err(invalid(
                    format!("system.formation.elevation_deg[{i}]"),
                    e,
                    format!(
                        "is outside limits [{}, {}]",
                        limits.elevation_min_deg, limits.elevation_max_deg
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_inertia() {
        let p = Payload {
            mass: 12.0,
            size: [1.0, 2.0, 3.0],
        };
        assert_eq!(p.inertia(), [13.0, 10.0, 5.0]);
    }
}
