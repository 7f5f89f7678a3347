//! Checks of a received sample before any process uses it: counts within capacity and every
//! active number finite. A sample that fails is treated as missing (never latched).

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
    /// A `count` above [`MAX_UAVS`] (or zero where the sample needs cables).
    Count(u32),
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.field)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        match self.reason {
            Reason::NotFinite => f.write_str(" is not finite"),
            Reason::Count(c) => write!(f, " = {c} is outside 1..={MAX_UAVS}"),
        }
    }
}

impl std::error::Error for Invalid {}

/// A sample type whose contents can be checked after it crossed a process boundary.
pub trait Validate {
    fn validate(&self) -> Result<(), Invalid>;
}

fn finite(field: &'static str, v: &[f64]) -> Result<(), Invalid> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Invalid {
            field,
            index: None,
            reason: Reason::NotFinite,
        })
    }
}

fn finite_each<const N: usize>(field: &'static str, v: &[[f64; N]]) -> Result<(), Invalid> {
    for (i, e) in v.iter().enumerate() {
        if !e.iter().all(|x| x.is_finite()) {
            return Err(Invalid {
                field,
                index: Some(i),
                reason: Reason::NotFinite,
            });
        }
    }
    Ok(())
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
        finite("feedback_force_world", &self.feedback_force_world)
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
            if !t.is_finite() {
                return Err(Invalid {
                    field: "thrust",
                    index: Some(i),
                    reason: Reason::NotFinite,
                });
            }
        }
        finite_each("torque", &self.torque[..m])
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
    fn measured_state_is_checked() {
        let mut s = state(8);
        s.measured.uav_position[5][0] = f64::NEG_INFINITY;
        let e = s.validate().unwrap_err();
        assert_eq!((e.field, e.index), ("measured.uav_position", Some(5)));
    }
}
