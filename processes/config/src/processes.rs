//! `[processes.*]`: period and deadline of each process (us), how old an input may be before
//! the process holds (ms, realtime), and the launcher's policy for it: whether it is restarted
//! when it dies, and after how long without a cycle it counts as stalled (realtime).
//!
//! The deadline counts from the cycle's release (its timer instant, or the publish time of the
//! input that woke it) and is at most the period. The plant's period is its physics step.

use crate::MAX_HOLD_MS;
use crate::error::{Check, invalid, positive, positive_at_most};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Processes {
    pub haptic: Timing,
    pub generator: Timing,
    pub controller: Timing,
    pub plant: Timing,
}

/// Period and deadline of one process (us), and its input stale limit (ms).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Timing {
    pub period_us: f64,
    pub deadline_us: f64,
    /// Realtime: an input older than this is stale and the process holds (ms, at most
    /// [`MAX_HOLD_MS`]). Used by the generator, the controller and the plant; the haptic loop
    /// fades its force on a plant state older than `haptic.stale_ms`.
    pub stale_ms: f64,
    /// The launcher restarts the process when it dies, and it rejoins the running session
    /// (both clock modes). Unset: yes for haptic, generator and controller; the plant cannot (it is the
    /// world: its death ends the session). See [`Processes::restarts`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restart: Option<bool>,
    /// Realtime: the launcher kills a process that ran no cycle for this long although it had
    /// work (its timer, or a new input), and its `restart` policy applies as to a death (ms;
    /// more than the period, at most [`MAX_STALL_MS`]; 0: not watched). A stalled plant ends
    /// the session. Lockstep pauses with a stalled process: no stall watch there.
    pub stall_ms: f64,
    /// Realtime: restarts of this process in one session before its next death ends the
    /// session (a crash loop); at most [`MAX_RESTARTS`].
    pub max_restarts: u32,
    /// Realtime, timed loops (haptic, plant): where in its period the loop's deadlines fall,
    /// on the machine-wide CLOCK_MONOTONIC grid (us, below the period). Unset:
    /// [`HAPTIC_PHASE_US`] for the haptic loop and [`PLANT_PHASE_US`] after it for the plant,
    /// so an operator command reaches the plant state the next haptic cycle reads. See
    /// [`Processes::phase_us`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_us: Option<f64>,
}

/// The haptic loop's default phase (us): off the whole milliseconds of CLOCK_MONOTONIC, where
/// the kernel's scheduler tick interrupts. A loop released on the tick waits behind its work:
/// haptic lateness p99 38-46 us at phase 0 against 3.6 us at phase 100 in the same set-up
/// (docs/measurements.md#real-time).
pub const HAPTIC_PHASE_US: f64 = 100.0;

/// The plant's default phase after the haptic loop's (us): room for the chain in between
/// (generator and controller compute and three event wake-ups, about 100 us at p50 and under
/// 250 us at p99 on the reference machine: docs/measurements.md#real-time).
pub const PLANT_PHASE_US: f64 = 300.0;

/// Longest stall watch (ms): the launcher's 60 s no-progress guard covers the rest.
pub const MAX_STALL_MS: f64 = 60_000.0;
/// Most restarts of one process in one session (`processes.<name>.max_restarts`).
pub const MAX_RESTARTS: u32 = 1000;

impl Default for Timing {
    fn default() -> Self {
        Self {
            period_us: 1000.0,
            deadline_us: 1000.0,
            // Ten periods of the 1 kHz chain.
            stale_ms: 10.0,
            restart: None,
            // Twenty periods of the 1 kHz chain: twice the stale limit, so readers hold first.
            stall_ms: 20.0,
            max_restarts: 10,
            phase_us: None,
        }
    }
}

impl Timing {
    /// `name` is the process, as in `processes.<name>`.
    pub fn validate(&self, name: &str) -> Check {
        positive(&format!("processes.{name}.period_us"), self.period_us)?;
        positive(&format!("processes.{name}.deadline_us"), self.deadline_us)?;
        positive_at_most(
            &format!("processes.{name}.stale_ms"),
            self.stale_ms,
            MAX_HOLD_MS,
            " ms",
        )?;
        let stall = format!("processes.{name}.stall_ms");
        if !(self.stall_ms.is_finite() && self.stall_ms >= 0.0) {
            return Err(invalid(
                stall,
                self.stall_ms,
                "must be a number of ms, or 0 (not watched)",
            ));
        }
        if self.stall_ms > MAX_STALL_MS {
            return Err(invalid(
                stall,
                self.stall_ms,
                format!("must be at most {MAX_STALL_MS} ms"),
            ));
        }
        if self.stall_ms > 0.0 && self.stall_ms * 1e3 <= self.period_us {
            return Err(invalid(
                stall,
                self.stall_ms,
                format!(
                    "must exceed the period ({} us), or be 0 (not watched)",
                    self.period_us
                ),
            ));
        }
        if self.max_restarts > MAX_RESTARTS {
            return Err(invalid(
                format!("processes.{name}.max_restarts"),
                self.max_restarts,
                format!("must be at most {MAX_RESTARTS}"),
            ));
        }
        if let Some(ph) = self.phase_us
            && !(ph >= 0.0 && ph < self.period_us)
        {
            return Err(invalid(
                format!("processes.{name}.phase_us"),
                ph,
                format!("must be in [0, {}) us (the period)", self.period_us),
            ));
        }
        if self.deadline_us > self.period_us {
            return Err(invalid(
                format!("processes.{name}.deadline_us"),
                self.deadline_us,
                format!("is longer than the period ({} us)", self.period_us),
            ));
        }
        Ok(())
    }
}

impl Processes {
    /// The timing of control process `name` (`haptic`, `generator`, `controller`, `plant`).
    pub fn timing(&self, name: &str) -> Option<&Timing> {
        match name {
            "haptic" => Some(&self.haptic),
            "generator" => Some(&self.generator),
            "controller" => Some(&self.controller),
            "plant" => Some(&self.plant),
            _ => None,
        }
    }

    /// Where in its period timed loop `name` releases (us): its `phase_us`, else
    /// [`HAPTIC_PHASE_US`] for the haptic loop and the haptic loop's phase plus
    /// [`PLANT_PHASE_US`] for the plant.
    pub fn phase_us(&self, name: &str) -> f64 {
        match (name, self.timing(name).and_then(|t| t.phase_us)) {
            (_, Some(ph)) => ph,
            ("plant", None) => (self.phase_us("haptic") + PLANT_PHASE_US) % self.plant.period_us,
            _ => HAPTIC_PHASE_US,
        }
    }

    /// How often the launcher restarts process `name` in one session (0 when it does not
    /// restart it at all).
    pub fn max_restarts(&self, name: &str) -> u32 {
        match self.timing(name) {
            Some(t) if self.restarts(name) => t.max_restarts,
            _ => 0,
        }
    }

    /// Whether the launcher restarts process `name` when it dies.
    pub fn restarts(&self, name: &str) -> bool {
        let (t, default) = match name {
            "haptic" => (&self.haptic, true),
            "generator" => (&self.generator, true),
            "controller" => (&self.controller, true),
            _ => return false,
        };
        t.restart.unwrap_or(default)
    }

    /// `plant_dt` (s): the plant publishes one state per step, so its period is the step.
    pub fn validate(&self, plant_dt: f64) -> Check {
        for (name, t) in [
            ("haptic", &self.haptic),
            ("generator", &self.generator),
            ("controller", &self.controller),
            ("plant", &self.plant),
        ] {
            t.validate(name)?;
        }
        if self.plant.restart == Some(true) {
            return Err(invalid(
                "processes.plant.restart",
                true,
                "the plant is the world: its death ends the session",
            ));
        }
        let period = self.plant.period_us;
        if (self.haptic.period_us - period).abs() > 1e-6 {
            return Err(invalid(
                "processes.haptic.period_us",
                self.haptic.period_us,
                format!(
                    "must equal the plant's period ({period} us): each operator command paces one \
                     generator step, shaped over one plant step"
                ),
            ));
        }
        if (period - plant_dt * 1e6).abs() > 1e-6 {
            return Err(invalid(
                "processes.plant.period_us",
                period,
                format!(
                    "must equal plant.dt ({} us): the plant publishes one state per step",
                    plant_dt * 1e6
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plant_releases_after_the_haptic_loop_unless_told_otherwise() {
        let mut p = Processes::default();
        assert_eq!(p.phase_us("haptic"), HAPTIC_PHASE_US);
        assert_eq!(p.phase_us("plant"), HAPTIC_PHASE_US + PLANT_PHASE_US);
        // The plant follows a haptic loop moved elsewhere, within its period.
        p.haptic.phase_us = Some(800.0);
        assert_eq!(p.phase_us("plant"), 100.0);
        p.haptic.phase_us = None;
        p.plant.phase_us = Some(0.0);
        assert_eq!(p.phase_us("plant"), 0.0);
        assert!(p.validate(0.001).is_ok());
        p.haptic.phase_us = Some(1000.0);
        let e = p.validate(0.001).unwrap_err();
        assert_eq!(e.field(), Some("processes.haptic.phase_us"));
    }

    #[test]
    fn control_processes_restart_by_default_and_the_plant_cannot() {
        let mut p = Processes::default();
        for n in ["haptic", "generator", "controller"] {
            assert!(p.restarts(n), "{n}");
        }
        assert!(!p.restarts("plant"));
        p.generator.restart = Some(false);
        assert!(!p.restarts("generator"));
        assert!(p.validate(0.001).is_ok());
        p.plant.restart = Some(true);
        let e = p.validate(0.001).unwrap_err();
        assert_eq!(e.field(), Some("processes.plant.restart"));
    }

    #[test]
    fn restarts_are_bounded() {
        let mut p = Processes::default();
        assert_eq!(p.max_restarts("generator"), 10);
        assert_eq!(p.max_restarts("plant"), 0);
        p.haptic.max_restarts = MAX_RESTARTS;
        assert!(p.validate(0.001).is_ok());
        p.generator.restart = Some(false);
        assert_eq!(p.max_restarts("generator"), 0);
        p.haptic.max_restarts = MAX_RESTARTS + 1;
        let e = p.validate(0.001).unwrap_err();
        assert_eq!(e.field(), Some("processes.haptic.max_restarts"));
        assert!(e.to_string().contains("1001"), "{e}");
    }

    #[test]
    fn the_stall_watch_is_bounded_and_named_in_errors() {
        let p = Processes::default();
        for n in ["haptic", "generator", "controller", "plant"] {
            assert_eq!(p.timing(n).unwrap().stall_ms, 20.0, "{n}");
        }
        assert!(p.timing("monitor").is_none());
        for (v, ok) in [
            (0.0, true),
            (1.5, true),
            (MAX_STALL_MS, true),
            (1.0, false),
            (0.5, false),
            (-1.0, false),
            (f64::NAN, false),
            (MAX_STALL_MS + 1.0, false),
        ] {
            let mut q = Processes::default();
            q.controller.stall_ms = v;
            match q.validate(0.001) {
                Ok(()) => assert!(ok, "{v} accepted"),
                Err(e) => {
                    assert!(!ok, "{v} refused: {e}");
                    assert_eq!(e.field(), Some("processes.controller.stall_ms"));
                    assert!(e.to_string().contains(&v.to_string()), "{e}");
                }
            }
        }
    }
}
