//! `[disturbances]`: the external forces applied during the session (section 5.2).
//!
//! Times in s from the session start; the preset fixes the forces themselves.

use crate::choice::choice;
use crate::error::{Check, non_negative, positive};
use serde::{Deserialize, Serialize};

choice! {
    /// Which disturbances are applied.
    pub enum DisturbancePreset in "disturbances.preset" {
        /// No disturbance.
        None = "none",
        /// D1-D4 of section 5.2, each `phase_s` long, `gap_s` apart.
        Paper = "paper",
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbances {
    pub preset: DisturbancePreset,
    /// When D1 starts (s).
    pub start_s: f64,
    /// Length of each of D1-D4 (s).
    pub phase_s: f64,
    /// Quiet time between them (s), 5 s in the paper.
    pub gap_s: f64,
}

impl Default for Disturbances {
    fn default() -> Self {
        Self {
            preset: DisturbancePreset::None,
            start_s: 5.0,
            phase_s: 10.0,
            gap_s: 5.0,
        }
    }
}

impl Disturbances {
    /// End time of the last phase, 0 without disturbances.
    pub fn end_s(&self) -> f64 {
        match self.preset {
            DisturbancePreset::Paper => self.start_s + 4.0 * self.phase_s + 3.0 * self.gap_s,
            DisturbancePreset::None => 0.0,
        }
    }

    pub fn validate(&self) -> Check {
        non_negative("disturbances.start_s", self.start_s)?;
        positive("disturbances.phase_s", self.phase_s)?;
        non_negative("disturbances.gap_s", self.gap_s)
    }
}
