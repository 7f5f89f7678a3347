//! `[limits]`: the bounds the generator and controller keep (cable tensions, elevations, and the
//! payload reference's rates, App. A).
//!
//! Tensions in N, elevations in deg, velocities in m/s and rad/s, accelerations in m/s^2 and
//! rad/s^2.

use crate::error::{Check, finite, invalid, non_negative, positive};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    pub tension_min: f64,
    pub tension_max: f64,
    pub elevation_min_deg: f64,
    pub elevation_max_deg: f64,
    /// Payload reference velocity and acceleration bounds (App. A).
    pub velocity_max: f64,
    pub acceleration_max: f64,
    /// Payload reference jerk bound (m/s^3; not in the paper, `inf` turns it off), so that a
    /// push the DIB lets go or blocks does not jerk the cables. The default, 5, takes the
    /// acceleration from 0 to the default `acceleration_max` (0.5) in the default shaping time
    /// constant (0.1 s); it does not follow them. At least `generator.shaping_gain` x
    /// `acceleration_max`, or the shaping overshoots a push.
    pub jerk_max: f64,
    pub angular_velocity_max: f64,
    pub angular_acceleration_max: f64,
    pub elevation_rate_max: f64,
    pub elevation_acceleration_max: f64,
    /// How fast a cable the obstacles moved off the desired formation turns back to it by
    /// itself (rad/s of the cable's direction; not in the paper, whose Eq. 30 returns it at
    /// `k e`, `inf` restores that). The default, 0.15, is `elevation_rate_max`'s: the
    /// formation goes back no faster than the operator may reshape it.
    pub restore_rate_max: f64,
    /// Range of the payload reference's roll and pitch, |angle| <= this (deg, below 90): the
    /// rotational shaping brakes them to rest at it (5.1.2).
    pub roll_max_deg: f64,
    pub pitch_max_deg: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            tension_min: 0.1,
            tension_max: 10.0,
            elevation_min_deg: 25.0,
            elevation_max_deg: 70.0,
            velocity_max: 1.0,
            acceleration_max: 0.5,
            jerk_max: 5.0,
            angular_velocity_max: 0.3,
            angular_acceleration_max: 0.3,
            elevation_rate_max: 0.15,
            elevation_acceleration_max: 0.3,
            restore_rate_max: 0.15,
            roll_max_deg: 30.0,
            pitch_max_deg: 30.0,
        }
    }
}

impl Limits {
    pub fn validate(&self) -> Check {
        non_negative("limits.tension_min", self.tension_min)?;
        positive("limits.tension_max", self.tension_max)?;
        if self.tension_min >= self.tension_max {
            return Err(invalid(
                "limits.tension_min",
                self.tension_min,
                format!("must be below limits.tension_max = {}", self.tension_max),
            ));
        }
        finite("limits.elevation_min_deg", self.elevation_min_deg)?;
        finite("limits.elevation_max_deg", self.elevation_max_deg)?;
        if !(0.0 < self.elevation_min_deg
            && self.elevation_min_deg < self.elevation_max_deg
            && self.elevation_max_deg < 90.0)
        {
            return Err(invalid(
                "limits.elevation_min_deg",
                self.elevation_min_deg,
                format!(
                    "need 0 < elevation_min_deg < elevation_max_deg ({}) < 90: \
                     0 and 90 deg are singular (Fig. 7)",
                    self.elevation_max_deg
                ),
            ));
        }
        positive("limits.velocity_max", self.velocity_max)?;
        positive("limits.acceleration_max", self.acceleration_max)?;
        positive("limits.angular_velocity_max", self.angular_velocity_max)?;
        positive(
            "limits.angular_acceleration_max",
            self.angular_acceleration_max,
        )?;
        positive("limits.elevation_rate_max", self.elevation_rate_max)?;
        if self.restore_rate_max.is_nan() || self.restore_rate_max <= 0.0 {
            return Err(invalid(
                "limits.restore_rate_max",
                self.restore_rate_max,
                "must be positive (inf: Eq. 30 as printed)",
            ));
        }
        positive(
            "limits.elevation_acceleration_max",
            self.elevation_acceleration_max,
        )?;
        for (field, v) in [
            ("limits.roll_max_deg", self.roll_max_deg),
            ("limits.pitch_max_deg", self.pitch_max_deg),
        ] {
            if !(v > 0.0 && v < 90.0) {
                return Err(invalid(field, v, "must be in (0, 90) deg"));
            }
        }
        Ok(())
    }

    /// `jerk_max` against the shaping gain `k_r` (1/s): the jerk-limited Eq. 48 tracks a
    /// step of the input without overshoot only while `jerk_max >= k_r * acceleration_max`
    /// (`least` is positive, so this also rejects zero and negatives; `inf` passes).
    pub fn validate_jerk(&self, shaping_gain: f64) -> Check {
        let least = shaping_gain * self.acceleration_max;
        if self.jerk_max.is_nan() || self.jerk_max < least {
            return Err(invalid(
                "limits.jerk_max",
                self.jerk_max,
                format!(
                    "must be at least generator.shaping_gain x limits.acceleration_max = {least} \
                     m/s^3 (inf: no bound), or the shaping overshoots a push"
                ),
            ));
        }
        Ok(())
    }

    /// The start's roll and pitch lie within the range (`initial.rpy_deg`).
    pub fn validate_start(&self, rpy_deg: &[f64; 3]) -> Check {
        for (k, field, max) in [
            (0, "roll_max_deg", self.roll_max_deg),
            (1, "pitch_max_deg", self.pitch_max_deg),
        ] {
            if rpy_deg[k].abs() > max {
                return Err(invalid(
                    format!("initial.rpy_deg[{k}]"),
                    rpy_deg[k],
                    format!("is beyond limits.{field} = {max}"),
                ));
            }
        }
        Ok(())
    }
}
