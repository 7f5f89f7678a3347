//! `[plant]`: the simulated physics (step, solver) and its sensor noise.
//!
//! Step in s, hold time in ms; noise as standard deviations in m, m/s, deg, rad/s and N.

use crate::MAX_HOLD_MS;
use crate::choice::choice;
use crate::error::{Check, invalid, non_negative, positive, positive_at_most};
use serde::{Deserialize, Serialize};

/// Coarsest physics step (s).
pub const MAX_DT: f64 = 0.01;
/// Most physics substeps per step: each one is a full solver pass inside the step's deadline.
pub const MAX_SUBSTEPS: u32 = 100;
/// Most solver iterations per substep, for the same reason.
pub const MAX_SOLVER_ITERATIONS: u32 = 100;

choice! {
    /// What the simulated UAVs do once actuation has been stale for `hold_ms` (realtime) or
    /// invalid for as long.
    pub enum Failsafe in "plant.failsafe" {
        /// Each autopilot holds its position (PX4-style offboard-loss hold): the payload stays.
        PositionHold = "position_hold",
        /// Level hover thrust, open loop: the payload drifts. For comparison only.
        HoverThrust = "hover_thrust",
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Plant {
    /// Physics step (s); the plant publishes one state per step.
    pub dt: f64,
    /// 1..=[`MAX_SUBSTEPS`].
    pub substeps: u32,
    /// 1..=[`MAX_SOLVER_ITERATIONS`].
    pub solver_iterations: u32,
    pub noise: Noise,
    /// Without fresh actuation for this long the simulated UAVs switch to their `failsafe` (ms,
    /// at most [`MAX_HOLD_MS`]); until then they keep the last valid actuation.
    pub hold_ms: f64,
    pub failsafe: Failsafe,
    /// How hard the on-board hold brakes the UAVs to a stop (m/s^2, at most
    /// [`MAX_HOLD_DECELERATION`]): the default is the payload's shaping bound
    /// (`limits.acceleration_max`), so the fleet never stops the payload harder than the
    /// system is built for.
    pub hold_deceleration: f64,
}

/// Hardest on-board braking (m/s^2): a multirotor's own limit is a few m/s^2.
pub const MAX_HOLD_DECELERATION: f64 = 10.0;

impl Default for Plant {
    fn default() -> Self {
        Self {
            dt: 0.001,
            substeps: 1,
            solver_iterations: 4,
            noise: Noise::default(),
            hold_ms: 50.0,
            failsafe: Failsafe::PositionHold,
            hold_deceleration: 0.5,
        }
    }
}

/// Standard deviations of the Gaussian sensor noise.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Noise {
    pub position: f64,
    pub velocity: f64,
    pub attitude_deg: f64,
    pub angular_velocity: f64,
    pub tension: f64,
}

impl Default for Noise {
    fn default() -> Self {
        Self {
            position: 0.0005,
            velocity: 0.002,
            attitude_deg: 0.02,
            angular_velocity: 0.002,
            tension: 0.02,
        }
    }
}

fn count_in(field: &str, v: u32, max: u32) -> Check {
    if (1..=max).contains(&v) {
        Ok(())
    } else {
        Err(invalid(field, v, format!("must be in 1..={max}")))
    }
}

impl Plant {
    pub fn validate(&self) -> Check {
        positive("plant.dt", self.dt)?;
        if self.dt > MAX_DT {
            return Err(invalid(
                "plant.dt",
                format!("{} s", self.dt),
                format!("is too coarse (max {MAX_DT})"),
            ));
        }
        count_in("plant.substeps", self.substeps, MAX_SUBSTEPS)?;
        count_in(
            "plant.solver_iterations",
            self.solver_iterations,
            MAX_SOLVER_ITERATIONS,
        )?;
        self.noise.validate()?;
        positive_at_most("plant.hold_ms", self.hold_ms, MAX_HOLD_MS, " ms")?;
        positive_at_most(
            "plant.hold_deceleration",
            self.hold_deceleration,
            MAX_HOLD_DECELERATION,
            " m/s^2",
        )
    }
}

impl Noise {
    pub fn validate(&self) -> Check {
        non_negative("plant.noise.position", self.position)?;
        non_negative("plant.noise.velocity", self.velocity)?;
        non_negative("plant.noise.attitude_deg", self.attitude_deg)?;
        non_negative("plant.noise.angular_velocity", self.angular_velocity)?;
        non_negative("plant.noise.tension", self.tension)
    }
}
