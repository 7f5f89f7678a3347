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
    /// End the session this long after the goal is first reached (s; the plant ends it, so
    /// lockstep runs stop early). Absent: the session runs its whole duration.
    pub end_after_s: Option<f64>,
}

impl Goal {
    /// Whether there is anything to reach.
    pub fn is_set(&self) -> bool {
        self.position.is_some() || self.rpy_deg.is_some()
    }

    /// The payload at `p` (m) with orientation `q` (`[w, x, y, z]`) is at the goal: inside
    /// the box and within the orientation tolerance, each where given; never without a goal.
    pub fn reached(&self, p: &[f64; 3], q: &[f64; 4]) -> bool {
        if !self.is_set() {
            return false;
        }
        let pos_ok = self
            .position
            .is_none_or(|c| (0..3).all(|i| (p[i] - c[i]).abs() <= self.half_extents[i]));
        let rot_ok = self.rpy_deg.is_none_or(|r| {
            let g = nalgebra::UnitQuaternion::from_euler_angles(
                r[0].to_radians(),
                r[1].to_radians(),
                r[2].to_radians(),
            );
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[0], q[1], q[2], q[3],
            ));
            g.angle_to(&q).to_degrees() <= self.orientation_tolerance_deg
        });
        pos_ok && rot_ok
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
        if let Some(e) = self.end_after_s {
            if !self.is_set() {
                return Err(crate::error::invalid(
                    "goal.end_after_s",
                    e,
                    "needs a goal (goal.position or goal.rpy_deg)",
                ));
            }
            crate::error::non_negative("goal.end_after_s", e)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reached_needs_the_box_and_the_orientation() {
        let mut g = Goal {
            position: Some([1.0, 0.0, 4.0]),
            half_extents: [0.5; 3],
            ..Default::default()
        };
        let level = [1.0, 0.0, 0.0, 0.0];
        assert!(g.reached(&[1.4, -0.4, 4.4], &level));
        assert!(!g.reached(&[1.6, 0.0, 4.0], &level));
        g.rpy_deg = Some([0.0, 0.0, 90.0]);
        g.orientation_tolerance_deg = 1.0;
        assert!(!g.reached(&[1.0, 0.0, 4.0], &level));
        // 89.5 deg about z: w = cos(44.75 deg), z = sin(44.75 deg).
        let h = 89.5f64.to_radians() / 2.0;
        assert!(g.reached(&[1.0, 0.0, 4.0], &[h.cos(), 0.0, 0.0, h.sin()]));
        assert!(!Goal::default().reached(&[0.0; 3], &level));
    }

    #[test]
    fn ending_after_the_goal_needs_a_goal() {
        let g = Goal {
            end_after_s: Some(5.0),
            ..Default::default()
        };
        let e = g.validate().unwrap_err();
        assert_eq!(e.field(), Some("goal.end_after_s"));
        let g = Goal {
            position: Some([0.0; 3]),
            half_extents: [0.5; 3],
            end_after_s: Some(-1.0),
            ..Default::default()
        };
        assert_eq!(g.validate().unwrap_err().field(), Some("goal.end_after_s"));
    }
}
