//! `[marks]`: what a session must achieve to pass (section 5 and the issues' acceptance).
//!
//! Each mark absent or false is not judged; the monitor writes each judged mark and the verdict
//! into the outcome. Distances in m, angles in deg.

use crate::error::{Check, invalid, non_negative, positive};
use crate::{DisturbancePreset, Disturbances, Goal};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Marks {
    /// The goal of `[goal]` is reached.
    pub goal_reached: bool,
    /// Every cable and UAV stays at least this far from every obstacle (m; the paper: 0.3).
    pub min_clearance_m: Option<f64>,
    /// Every two UAVs stay at least this far apart, surface to surface as spheres of
    /// `system.uav.radius` (m; 0: they never touch).
    pub min_uav_separation_m: Option<f64>,
    /// Every measured tension stays within `[limits.tension_min, limits.tension_max]` at every
    /// tick (ground truth).
    pub tensions_within_limits: bool,
    /// Largest payload orientation error to its reference (deg).
    pub max_orientation_error_deg: Option<f64>,
    /// RMS payload position error to its reference (m).
    pub max_rms_position_error_m: Option<f64>,
    /// No body touches an obstacle.
    pub no_collisions: bool,
    /// The DIB is active at least once.
    pub dib_active: bool,
    /// The operator's first "shrink" falls in a DIB interval, and that interval ends before the
    /// session does: the squeeze released the block (5.1.1).
    pub dib_released_after_shrink: bool,
    /// Every disturbance phase of `[disturbances]` is back within the settle bounds.
    pub disturbances_recovered: bool,
    /// The feedback stays passive: the energy it put into the device never exceeds the energy
    /// tank's bound (its initial level plus what it extracted).
    pub passive: bool,
}

impl Marks {
    /// A mark that judges the goal or the disturbances needs them configured.
    pub fn validate(&self, goal: &Goal, disturbances: &Disturbances) -> Check {
        if let Some(d) = self.min_clearance_m {
            non_negative("marks.min_clearance_m", d)?;
        }
        if let Some(d) = self.min_uav_separation_m {
            non_negative("marks.min_uav_separation_m", d)?;
        }
        if let Some(d) = self.max_orientation_error_deg {
            positive("marks.max_orientation_error_deg", d)?;
        }
        if let Some(d) = self.max_rms_position_error_m {
            positive("marks.max_rms_position_error_m", d)?;
        }
        if self.goal_reached && !goal.is_set() {
            return Err(invalid(
                "marks.goal_reached",
                true,
                "is set but [goal] has neither a position nor an orientation",
            ));
        }
        if self.disturbances_recovered && disturbances.preset == DisturbancePreset::None {
            return Err(invalid(
                "marks.disturbances_recovered",
                true,
                "is set but disturbances.preset is \"none\"",
            ));
        }
        Ok(())
    }
}
