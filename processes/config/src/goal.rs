//! `[goal]`: where the operator must bring the payload (sections 5.1.1, 5.1.2); empty for hover.
//!
//! Position and half extents in m (world frame); orientation and its tolerance in deg.

use crate::error::{Check, all_finite, all_positive, positive};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Goal {
    /// Centre of the goal box (m); absent: no position goal.
    pub position: Option<[f64; 3]>,
    pub half_extents: [f64; 3],
    /// Goal orientation (deg); absent: no orientation goal.
    pub rpy_deg: Option<[f64; 3]>,
    pub orientation_tolerance_deg: f64,
}

impl Goal {
    /// Whether there is anything to reach.
    pub fn is_set(&self) -> bool {
        self.position.is_some() || self.rpy_deg.is_some()
    }

    pub fn validate(&self) -> Check {
        if let Some(p) = &self.position {
            all_finite("goal.position", p)?;
            all_positive("goal.half_extents", &self.half_extents)?;
        }
        if let Some(r) = &self.rpy_deg {
            all_finite("goal.rpy_deg", r)?;
            positive(
                "goal.orientation_tolerance_deg",
                self.orientation_tolerance_deg,
            )?;
        }
        Ok(())
    }
}
