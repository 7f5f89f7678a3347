//! `[generator]`: the shared-control generator (sections 4.1.2, 4.2, App. A): the obstacle
//! potential, the shapes it keeps clear, the DIB and the input shaping.
//!
//! Distances in m, rates in m/s, gains in 1/s, time constants in s.

use crate::choice::choice;
use crate::error::{Check, finite, invalid, non_negative, positive};
use serde::{Deserialize, Serialize};

/// Most spheres per cable in the clearance shapes (Fig. 4a).
pub const MAX_CABLE_SPHERES: u32 = 16;

choice! {
    /// How the DIB measures the capability along the commanded direction.
    pub enum DibMetric in "generator.dib_metric" {
        /// Eq. 32.
        ClosedForm = "closed_form",
        /// The force along d that keeps the rest of the wrench at gravity compensation (an LP).
        Lp = "lp",
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Generator {
    /// Potential U (Fig. 4b): zero beyond delta_max, unbounded toward delta_min (m of surface
    /// clearance), numerically capped at u_max (m/s); gain k of the FIRAS form.
    pub delta_min: f64,
    pub delta_max: f64,
    pub potential_gain: f64,
    pub potential_max: f64,
    /// The UAVs keep apart from each other (beyond the paper): a potential of U's form over
    /// the surface-to-surface separation of two UAV spheres (`system.uav.radius`), zero beyond
    /// `separation_max`, unbounded toward `separation_min` (m), with U's gain and cap, turns
    /// both away from each other. `separation_max = 0` (the default): off, the paper's
    /// obstacles only; 0.4 m keeps the default formation's neighbours (0.89 m apart) out of
    /// its range.
    pub separation_min: f64,
    pub separation_max: f64,
    /// Shapes of Fig. 4a: payload spheres (radius, m), spheres per cable and their radius.
    pub payload_sphere_radius: f64,
    pub cable_spheres: u32,
    pub cable_sphere_radius: f64,
    /// DIB thresholds (Eqs. 33-34) and metric.
    pub eps_trn: f64,
    pub eps_rot: f64,
    pub dib_metric: DibMetric,
    /// The DIB also blocks the operator's push while the tension distribution of the
    /// reference configuration N_ref (carrying the payload's weight and the acceleration the
    /// push may ask for, `limits.acceleration_max` along it) leaves less than this fraction of
    /// the room to the tension bounds that the desired configuration N_des leaves (default
    /// 0.5; 0: off, the paper's DIB alone).
    pub tension_headroom_ratio: f64,
    /// Input shaping (App. A): low-pass time constant (s), tracking gains k_r, k_eta (1/s).
    pub shaping_time_constant_s: f64,
    pub shaping_gain: f64,
    /// Internal motions tracking (Eq. 30) gains and the omega_obs derivative filter (s).
    pub k_eta: f64,
    pub k_alpha: f64,
    pub derivative_time_constant_s: f64,
    /// A stale or invalid operator command is replaced by the last valid one for this long,
    /// then by none (the shaping brakes the payload to rest): a haptic process restarted after
    /// a stall is back within it, and the payload neither brakes nor lurches meanwhile (ms, at
    /// most [`crate::MAX_HOLD_MS`]; 0: no input at once). A device that reports itself not
    /// valid gives no input at once.
    pub hold_ms: f64,
}

impl Default for Generator {
    fn default() -> Self {
        Self {
            delta_min: 0.3,
            delta_max: 1.0,
            potential_gain: 0.02,
            potential_max: 5.0,
            separation_min: 0.1,
            separation_max: 0.0,
            payload_sphere_radius: 0.235,
            cable_spheres: 5,
            cable_sphere_radius: 0.05,
            eps_trn: 0.92,
            eps_rot: 0.88,
            dib_metric: DibMetric::ClosedForm,
            tension_headroom_ratio: 0.5,
            shaping_time_constant_s: 0.1,
            shaping_gain: 5.0,
            k_eta: 2.0,
            k_alpha: 2.0,
            derivative_time_constant_s: 0.02,
            hold_ms: 100.0,
        }
    }
}

impl Generator {
    /// `plant_dt` (s) bounds the shaping gain: the shaper steps once per plant state.
    pub fn validate(&self, plant_dt: f64) -> Check {
        if !(0.0..1.0).contains(&self.tension_headroom_ratio) {
            return Err(invalid(
                "generator.tension_headroom_ratio",
                self.tension_headroom_ratio,
                "must be in [0, 1)",
            ));
        }
        finite("generator.hold_ms", self.hold_ms)?;
        if !(0.0..=crate::MAX_HOLD_MS).contains(&self.hold_ms) {
            return Err(invalid(
                "generator.hold_ms",
                self.hold_ms,
                format!("must be in [0, {}] ms", crate::MAX_HOLD_MS),
            ));
        }
        positive("generator.delta_min", self.delta_min)?;
        positive("generator.delta_max", self.delta_max)?;
        if self.delta_min >= self.delta_max {
            return Err(invalid(
                "generator.delta_min",
                self.delta_min,
                format!("must be below generator.delta_max = {}", self.delta_max),
            ));
        }
        non_negative("generator.separation_max", self.separation_max)?;
        if self.separation_max > 0.0 {
            finite("generator.separation_min", self.separation_min)?;
            if !(0.0 <= self.separation_min && self.separation_min < self.separation_max) {
                return Err(invalid(
                    "generator.separation_min",
                    self.separation_min,
                    format!(
                        "must be in [0, generator.separation_max = {}) (separation_max = 0 \
                         turns the separation off)",
                        self.separation_max
                    ),
                ));
            }
        }
        positive("generator.potential_gain", self.potential_gain)?;
        positive("generator.potential_max", self.potential_max)?;
        positive(
            "generator.payload_sphere_radius",
            self.payload_sphere_radius,
        )?;
        if !(1..=MAX_CABLE_SPHERES).contains(&self.cable_spheres) {
            return Err(invalid(
                "generator.cable_spheres",
                self.cable_spheres,
                format!("must be in 1..={MAX_CABLE_SPHERES}"),
            ));
        }
        positive("generator.cable_sphere_radius", self.cable_sphere_radius)?;
        for (f, v) in [
            ("generator.eps_trn", self.eps_trn),
            ("generator.eps_rot", self.eps_rot),
        ] {
            finite(f, v)?;
            if !(0.0 < v && v < 1.0) {
                return Err(invalid(f, v, "must be in (0, 1)"));
            }
        }
        positive(
            "generator.shaping_time_constant_s",
            self.shaping_time_constant_s,
        )?;
        positive("generator.shaping_gain", self.shaping_gain)?;
        if self.shaping_gain * plant_dt > 1.0 {
            return Err(invalid(
                "generator.shaping_gain",
                format!("{} 1/s", self.shaping_gain),
                format!("times plant.dt ({plant_dt} s) must not exceed 1"),
            ));
        }
        positive("generator.k_eta", self.k_eta)?;
        positive("generator.k_alpha", self.k_alpha)?;
        positive(
            "generator.derivative_time_constant_s",
            self.derivative_time_constant_s,
        )
    }
}
