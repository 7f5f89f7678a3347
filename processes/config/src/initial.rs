//! `[initial]`: where the payload starts, hovering in the desired formation.
//!
//! Position in m (world frame, z up); roll-pitch-yaw in deg.

use crate::error::{Check, all_finite};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    pub position: [f64; 3],
    pub rpy_deg: [f64; 3],
}

impl Default for Initial {
    fn default() -> Self {
        Self {
            position: [0.0, 0.0, 4.0],
            rpy_deg: [0.0; 3],
        }
    }
}

impl Initial {
    pub fn validate(&self) -> Check {
        all_finite("initial.position", &self.position)?;
        all_finite("initial.rpy_deg", &self.rpy_deg)
    }
}
