//! `[controller]`: the payload task-space controller, the tension distribution and the UAV
//! loops (sections 4.3, Eqs. 35, 39, 44).
//!
//! Gains are per axis in the order given on each field; angles in deg, times in ms.

use crate::MAX_HOLD_MS;
use crate::choice::choice;
use crate::error::{Check, all_positive, finite, invalid, positive, positive_at_most};
use serde::{Deserialize, Serialize};

choice! {
    /// Where the controller takes each cable's anchor to be.
    pub enum AnchorModel in "controller.anchor" {
        /// At `system.uav.anchor_offset` from the UAV's centre of mass, as built: the anchor is
        /// located from the measured pose and the cable's torque about the centre of mass is
        /// fed forward.
        Offset = "offset",
        /// At the centre of mass, as the paper's controller assumes (Assumption 1): no anchor
        /// offset and no cable torque, left to the attitude loop.
        CentreOfMass = "com",
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Controller {
    /// Tension distribution target t_tilde = t_min + alpha (t_max - t_min) (Eq. 39).
    pub alpha: f64,
    /// The tension distribution keeps every cable this far inside `[limits.tension_min,
    /// limits.tension_max]` whenever the task allows, and uses the bounds only when it does
    /// not (N; 0 turns it off; twice it must be below the tension range).
    pub tension_margin: f64,
    /// Payload task-space gains K2 (stiffness) and K1 (damping), Eq. 35: [x y z roll pitch yaw].
    pub payload_kp: [f64; 6],
    pub payload_kd: [f64; 6],
    /// UAV outer loop gains k2 (position) and k1 (velocity), section 4.3.2.
    pub uav_kp: f64,
    pub uav_kd: f64,
    /// UAV inner loop gains k_p and k_d (Eq. 44): [roll pitch yaw].
    pub attitude_kp: [f64; 3],
    pub attitude_kd: [f64; 3],
    pub max_tilt_deg: f64,
    /// After this long without fresh inputs the controller commands its safe state (ms, at
    /// most [`MAX_HOLD_MS`]).
    pub hold_ms: f64,
    /// The anchor model: `"offset"` (default) or `"com"` (Assumption 1, the paper's).
    pub anchor: AnchorModel,
}

impl Default for Controller {
    fn default() -> Self {
        Self {
            alpha: 0.5,
            // A cable at 0.1 N goes slack at the first centimetre of lag; 0.5 N above it holds.
            tension_margin: 0.5,
            // 4 rad/s in translation, 8 rad/s in rotation, critically damped (kd = 2 sqrt(kp)).
            // Stiff enough that the 5 N step of D1 moves the payload < 10 cm and < 5 deg.
            payload_kp: [16.0, 16.0, 16.0, 64.0, 64.0, 64.0],
            payload_kd: [8.0, 8.0, 8.0, 16.0, 16.0, 16.0],
            // Outer loop at 5 rad/s, critically damped; inner loop 7x faster in roll/pitch.
            uav_kp: 25.0,
            uav_kd: 10.0,
            attitude_kp: [1225.0, 1225.0, 225.0],
            attitude_kd: [70.0, 70.0, 30.0],
            max_tilt_deg: 45.0,
            hold_ms: 50.0,
            anchor: AnchorModel::Offset,
        }
    }
}

impl Controller {
    /// The margin against `[limits]`: twice it must fit in the tension range.
    pub fn validate_margin(&self, limits: &crate::Limits) -> Check {
        let range = limits.tension_max - limits.tension_min;
        if 2.0 * self.tension_margin >= range {
            return Err(invalid(
                "controller.tension_margin",
                self.tension_margin,
                format!("twice it must be below the tension range ({range} N)"),
            ));
        }
        Ok(())
    }

    pub fn validate(&self) -> Check {
        finite("controller.alpha", self.alpha)?;
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(invalid("controller.alpha", self.alpha, "must be in [0, 1]"));
        }
        finite("controller.tension_margin", self.tension_margin)?;
        if self.tension_margin < 0.0 {
            return Err(invalid(
                "controller.tension_margin",
                self.tension_margin,
                "must be >= 0",
            ));
        }
        all_positive("controller.payload_kp", &self.payload_kp)?;
        all_positive("controller.payload_kd", &self.payload_kd)?;
        positive("controller.uav_kp", self.uav_kp)?;
        positive("controller.uav_kd", self.uav_kd)?;
        all_positive("controller.attitude_kp", &self.attitude_kp)?;
        all_positive("controller.attitude_kd", &self.attitude_kd)?;
        positive("controller.max_tilt_deg", self.max_tilt_deg)?;
        if self.max_tilt_deg >= 90.0 {
            return Err(invalid(
                "controller.max_tilt_deg",
                self.max_tilt_deg,
                "must be below 90",
            ));
        }
        positive_at_most("controller.hold_ms", self.hold_ms, MAX_HOLD_MS, " ms")
    }
}
