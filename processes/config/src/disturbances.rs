//! `[disturbances]`: the external forces applied during the session (section 5.2).
//!
//! Times in s from the session start. The preset is the paper's D1-D4; `[[disturbances.events]]`
//! adds a user's own, applied on top of it:
//!
//! ```toml
//! [[disturbances.events]]
//! target = "payload"        # "payload", "uavs" (each of them) or "uav" (then `uav = i`)
//! quantity = "force"        # or "torque"; world frame, N or N m
//! vector = [0.0, 5.0, 0.0]
//! profile = "step"          # "step", "ramp" (`rise_s`), "sinusoid" (`omega`, `phase`), "gust"
//! start_s = 5.0
//! duration_s = 10.0
//! ```
//!
//! A gust is the "1 - cosine" gust: zero at its start and end, `vector` at mid-event.

use crate::MAX_DURATION_S;
use crate::choice::choice;
use crate::error::{Check, all_finite, count_at_most, finite, invalid, non_negative, positive};
use serde::{Deserialize, Serialize};

/// Most events in one config.
pub const MAX_DISTURBANCE_EVENTS: usize = 64;

/// Largest force (N) or torque (N m) of one event: far beyond what the fleet can hold, so only
/// a typo trips it.
pub const MAX_DISTURBANCE: f64 = 1e3;

choice! {
    /// What a disturbance event pushes.
    pub enum DisturbanceTarget in "disturbances.events.target" {
        /// The payload.
        Payload = "payload",
        /// Every UAV, the same vector on each.
        Uavs = "uavs",
        /// One UAV, `uav` (0-based).
        Uav = "uav",
    }
}

choice! {
    /// Force or torque.
    pub enum DisturbanceQuantity in "disturbances.events.quantity" {
        /// A force at the centre of mass (N).
        Force = "force",
        /// A torque (N m).
        Torque = "torque",
    }
}

choice! {
    /// Time profile of a disturbance event.
    pub enum DisturbanceProfile in "disturbances.events.profile" {
        /// The vector for the whole event.
        Step = "step",
        /// Linear from zero to the vector over `rise_s`, then held.
        Ramp = "ramp",
        /// The vector times `sin(omega (t - start_s) + phase)`.
        Sinusoid = "sinusoid",
        /// The "1 - cosine" gust over the event: zero, the vector at mid-event, zero.
        Gust = "gust",
    }
}

/// One `[[disturbances.events]]` entry.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceEvent {
    pub target: DisturbanceTarget,
    /// The UAV (0-based) of `target = "uav"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uav: Option<usize>,
    #[serde(default = "force")]
    pub quantity: DisturbanceQuantity,
    /// World frame, N or N m.
    pub vector: [f64; 3],
    #[serde(default = "step")]
    pub profile: DisturbanceProfile,
    pub start_s: f64,
    pub duration_s: f64,
    /// Rise time of a ramp (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rise_s: Option<f64>,
    /// Angular frequency of a sinusoid (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
    /// Phase of a sinusoid at `start_s` (rad), default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<f64>,
}

fn force() -> DisturbanceQuantity {
    DisturbanceQuantity::Force
}

fn step() -> DisturbanceProfile {
    DisturbanceProfile::Step
}

impl DisturbanceEvent {
    /// End of the event (s).
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    fn validate(&self, f: &str, uavs: usize) -> Check {
        all_finite(&format!("{f}.vector"), &self.vector)?;
        if let Some(x) = self.vector.iter().find(|x| x.abs() > MAX_DISTURBANCE) {
            return Err(invalid(
                format!("{f}.vector"),
                x,
                format!("is beyond {MAX_DISTURBANCE} N (N m)"),
            ));
        }
        non_negative(&format!("{f}.start_s"), self.start_s)?;
        positive(&format!("{f}.duration_s"), self.duration_s)?;
        if self.end_s() > MAX_DURATION_S {
            return Err(invalid(
                format!("{f}.duration_s"),
                self.duration_s,
                format!("ends after {MAX_DURATION_S} s"),
            ));
        }
        match (self.target, self.uav) {
            (DisturbanceTarget::Uav, None) => {
                return Err(invalid(
                    format!("{f}.uav"),
                    "(missing)",
                    "target = \"uav\" needs the UAV's index",
                ));
            }
            (DisturbanceTarget::Uav, Some(i)) if i >= uavs => {
                return Err(invalid(
                    format!("{f}.uav"),
                    i,
                    format!("the formation has {uavs} UAVs (0..{uavs})"),
                ));
            }
            (DisturbanceTarget::Payload | DisturbanceTarget::Uavs, Some(i)) => {
                return Err(invalid(
                    format!("{f}.uav"),
                    i,
                    "is only read with target = \"uav\"",
                ));
            }
            _ => {}
        }
        let only = |name: &str, set: bool, profile: &str| -> Check {
            if set {
                Err(invalid(
                    format!("{f}.{name}"),
                    "(set)",
                    format!("is only read with profile = \"{profile}\""),
                ))
            } else {
                Ok(())
            }
        };
        match self.profile {
            DisturbanceProfile::Ramp => match self.rise_s {
                Some(r) => positive(&format!("{f}.rise_s"), r)?,
                None => {
                    return Err(invalid(
                        format!("{f}.rise_s"),
                        "(missing)",
                        "profile = \"ramp\" needs a rise time",
                    ));
                }
            },
            _ => only("rise_s", self.rise_s.is_some(), "ramp")?,
        }
        match self.profile {
            DisturbanceProfile::Sinusoid => {
                match self.omega {
                    Some(w) => non_negative(&format!("{f}.omega"), w)?,
                    None => {
                        return Err(invalid(
                            format!("{f}.omega"),
                            "(missing)",
                            "profile = \"sinusoid\" needs an angular frequency (rad/s)",
                        ));
                    }
                }
                finite(&format!("{f}.phase"), self.phase.unwrap_or(0.0))
            }
            _ => {
                only("omega", self.omega.is_some(), "sinusoid")?;
                only("phase", self.phase.is_some(), "sinusoid")
            }
        }
    }
}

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
    /// The user's own events, on top of the preset.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<DisturbanceEvent>,
}

impl Default for Disturbances {
    fn default() -> Self {
        Self {
            preset: DisturbancePreset::None,
            start_s: 5.0,
            phase_s: 10.0,
            gap_s: 5.0,
            events: Vec::new(),
        }
    }
}

impl Disturbances {
    /// End time of the last phase or event, 0 without disturbances.
    pub fn end_s(&self) -> f64 {
        let preset = match self.preset {
            DisturbancePreset::Paper => self.start_s + 4.0 * self.phase_s + 3.0 * self.gap_s,
            DisturbancePreset::None => 0.0,
        };
        self.events
            .iter()
            .map(DisturbanceEvent::end_s)
            .fold(preset, f64::max)
    }

    /// Whether anything pushes at all.
    pub fn any(&self) -> bool {
        self.preset != DisturbancePreset::None || !self.events.is_empty()
    }

    /// `uavs`: the formation's UAV count (the bound of an event's `uav`).
    pub fn validate(&self, uavs: usize) -> Check {
        non_negative("disturbances.start_s", self.start_s)?;
        positive("disturbances.phase_s", self.phase_s)?;
        non_negative("disturbances.gap_s", self.gap_s)?;
        count_at_most(
            "disturbances.events",
            self.events.len(),
            MAX_DISTURBANCE_EVENTS,
            "events",
        )?;
        for (i, e) in self.events.iter().enumerate() {
            e.validate(&format!("disturbances.events[{i}]"), uavs)?;
        }
        Ok(())
    }
}
