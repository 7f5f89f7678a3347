//! Checks of a received sample before any process uses it: counts within capacity, flags 0 or
//! 1, and every active number finite and of a plausible magnitude (at most [`MAX_MAGNITUDE`]
//! in SI units: nothing in this system reaches a million metres, newtons or radians per
//! second, while random bits do half of the time). A sample that fails is treated as missing
//! (never latched).

use crate::{Actuation, CycleStats, HapticCommand, MAX_UAVS, PlantState, Reference, SystemState};
use core::fmt;

/// Why a sample was refused: the field and, for per-UAV arrays, the entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Invalid {
    pub field: &'static str,
    pub index: Option<usize>,
    pub reason: Reason,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    NotFinite,
    /// Finite but beyond [`MAX_MAGNITUDE`].
    Implausible,
    /// A `count` above [`MAX_UAVS`] (or zero where the sample needs cables).
    Count(u32),
    /// A flag that must be 0 or 1.
    Flag(u32),
}

/// Largest plausible magnitude of any number in a sample (SI units).
pub const MAX_MAGNITUDE: f64 = 1e6;

fn reason_of(x: f64) -> Option<Reason> {
    if !x.is_finite() {
        Some(Reason::NotFinite)
    } else if x.abs() > MAX_MAGNITUDE {
        Some(Reason::Implausible)
    } else {
        None
    }
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.field)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        match self.reason {
            Reason::NotFinite => f.write_str(" is not finite"),
            Reason::Implausible => {
                write!(f, " is beyond the plausible magnitude {MAX_MAGNITUDE:e}")
            }
            Reason::Count(c) => write!(f, " = {c} is outside 1..={MAX_UAVS}"),
            Reason::Flag(v) => write!(f, " = {v} is not 0 or 1"),
        }
    }
}

impl std::error::Error for Invalid {}

/// A sample type whose contents can be checked after it crossed a process boundary.
pub trait Validate {
    fn validate(&self) -> Result<(), Invalid>;
}

fn finite(field: &'static str, v: &[f64]) -> Result<(), Invalid> {
    match v.iter().find_map(|x| reason_of(*x)) {
        None => Ok(()),
        Some(reason) => Err(Invalid {
            field,
            index: None,
            reason,
        }),
    }
}

fn finite_each<const N: usize>(field: &'static str, v: &[[f64; N]]) -> Result<(), Invalid> {
    for (i, e) in v.iter().enumerate() {
        if let Some(reason) = e.iter().find_map(|x| reason_of(*x)) {
            return Err(Invalid {
                field,
                index: Some(i),
                reason,
            });
        }
    }
    Ok(())
}

fn flag(field: &'static str, v: u32) -> Result<(), Invalid> {
    if v <= 1 {
        Ok(())
    } else {
        Err(Invalid {
            field,
            index: None,
            reason: Reason::Flag(v),
        })
    }
}

fn active(field: &'static str, count: u32) -> Result<usize, Invalid> {
    if count == 0 || count as usize > MAX_UAVS {
        return Err(Invalid {
            field,
            index: None,
            reason: Reason::Count(count),
        });
    }
    Ok(count as usize)
}

impl Validate for HapticCommand {
    fn validate(&self) -> Result<(), Invalid> {
        finite("velocity", &self.velocity)?;
        finite("rpy_rate", &self.rpy_rate)?;
        finite("elevation_rate", &[self.elevation_rate])?;
        finite("feedback_force", &self.feedback_force)?;
        finite("feedback_force_world", &self.feedback_force_world)?;
        flag("mode", self.mode)?;
        flag("device_ok", self.device_ok)
    }
}

impl Validate for Reference {
    fn validate(&self) -> Result<(), Invalid> {
        let m = active("count", self.count)?;
        finite("position", &self.position)?;
        finite("rpy", &self.rpy)?;
        finite("velocity", &self.velocity)?;
        finite("angular_velocity", &self.angular_velocity)?;
        finite("acceleration", &self.acceleration)?;
        finite("angular_acceleration", &self.angular_acceleration)?;
        finite_each("anchor", &self.anchor[..m])?;
        finite_each("anchor_velocity", &self.anchor_velocity[..m])?;
        finite_each("anchor_acceleration", &self.anchor_acceleration[..m])?;
        finite_each("cable_direction", &self.cable_direction[..m])
    }
}

impl Validate for Actuation {
    fn validate(&self) -> Result<(), Invalid> {
        let m = active("count", self.count)?;
        for (i, t) in self.thrust[..m].iter().enumerate() {
            if let Some(reason) = reason_of(*t) {
                return Err(Invalid {
                    field: "thrust",
                    index: Some(i),
                    reason,
                });
            }
        }
        flag("tension_feasible", self.tension_feasible)?;
        flag("holding", self.holding)?;
        finite_each("torque", &self.torque[..m])?;
        let t = &self.tracked;
        finite("tracked.position", &t.position)?;
        finite("tracked.rpy", &t.rpy)?;
        finite("tracked.velocity", &t.velocity)?;
        finite("tracked.angular_velocity", &t.angular_velocity)?;
        finite("tracked.acceleration", &t.acceleration)?;
        finite("tracked.angular_acceleration", &t.angular_acceleration)
    }
}

fn system(prefix: &'static [&'static str; 5], s: &SystemState, m: usize) -> Result<(), Invalid> {
    finite(prefix[0], &s.payload_position)?;
    finite(prefix[0], &s.payload_orientation)?;
    finite(prefix[0], &s.payload_velocity)?;
    finite(prefix[0], &s.payload_angular_velocity)?;
    finite_each(prefix[1], &s.uav_position[..m])?;
    finite_each(prefix[2], &s.uav_orientation[..m])?;
    finite_each(prefix[3], &s.uav_velocity[..m])?;
    finite_each(prefix[3], &s.uav_angular_velocity[..m])?;
    finite(prefix[4], &s.tension[..m])
}

impl Validate for PlantState {
    fn validate(&self) -> Result<(), Invalid> {
        let m = active("count", self.count)?;
        finite("time_s", &[self.time_s])?;
        system(
            &[
                "measured.payload",
                "measured.uav_position",
                "measured.uav_orientation",
                "measured.uav_velocity",
                "measured.tension",
            ],
            &self.measured,
            m,
        )?;
        system(
            &[
                "truth.payload",
                "truth.uav_position",
                "truth.uav_orientation",
                "truth.uav_velocity",
                "truth.tension",
            ],
            &self.truth,
            m,
        )
    }
}

impl Validate for CycleStats {
    fn validate(&self) -> Result<(), Invalid> {
        finite("period_us", &[self.period_us, self.deadline_us])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(m: u32) -> PlantState {
        PlantState {
            count: m,
            ..Default::default()
        }
    }

    #[test]
    fn counts_outside_capacity_are_refused() {
        assert!(state(8).validate().is_ok());
        let e = state(17).validate().unwrap_err();
        assert_eq!(e.reason, Reason::Count(17));
        assert_eq!(e.to_string(), "count = 17 is outside 1..=16");
        assert!(state(0).validate().is_err());
    }

    #[test]
    fn a_nan_in_an_active_entry_names_it() {
        let mut a = Actuation {
            count: 4,
            ..Default::default()
        };
        a.torque[2][1] = f64::NAN;
        assert_eq!(
            a.validate().unwrap_err().to_string(),
            "torque[2] is not finite"
        );
        // Past `count` the entries are not looked at.
        a.torque[2][1] = 0.0;
        a.thrust[7] = f64::INFINITY;
        assert!(a.validate().is_ok());
        a.thrust[1] = f64::NAN;
        assert!(a.validate().is_err());
    }

    #[test]
    fn operator_command_must_be_finite() {
        let mut c = HapticCommand::default();
        assert!(c.validate().is_ok());
        c.elevation_rate = f64::NAN;
        assert_eq!(c.validate().unwrap_err().field, "elevation_rate");
    }

    #[test]
    fn implausible_magnitudes_and_flags_are_refused() {
        let mut c = HapticCommand::default();
        c.velocity[1] = 2.0e6;
        let e = c.validate().unwrap_err();
        assert_eq!((e.field, e.reason), ("velocity", Reason::Implausible));
        assert!(e.to_string().contains("plausible magnitude"), "{e}");
        c.velocity[1] = -MAX_MAGNITUDE;
        assert!(c.validate().is_ok());
        c.device_ok = 7;
        let e = c.validate().unwrap_err();
        assert_eq!(e.to_string(), "device_ok = 7 is not 0 or 1");
        let mut a = Actuation {
            count: 2,
            ..Default::default()
        };
        a.thrust[1] = 1e300;
        assert_eq!(a.validate().unwrap_err().reason, Reason::Implausible);
    }

    #[test]
    fn measured_state_is_checked() {
        let mut s = state(8);
        s.measured.uav_position[5][0] = f64::NEG_INFINITY;
        let e = s.validate().unwrap_err();
        assert_eq!((e.field, e.index), ("measured.uav_position", Some(5)));
    }
}
