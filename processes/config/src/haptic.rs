//! `[haptic]`: the operator's device and what stands in for it (a script, a simulated device
//! held by the virtual operator, a plugin, a recording), the command scaling (Eq. 46), the force
//! feedback (Eq. 47) and its passivity tank; `[haptic.operator]` is the virtual operator.
//!
//! Device travel in m, forces in N, energies in J, times in s except those in ms. Operator
//! waypoints are payload positions (m) in translation and roll-pitch-yaw (deg) in rotation.
//!
//! Device safety (sim and plugin drivers): a sample whose timestamp has not advanced for more
//! than `frozen_ms`, or went backwards, is a fault (zero command and force). Realtime only,
//! since they measure wall time: a `read` longer than `read_budget_ms` (at most the haptic
//! period) is a fault of its cycle, and a watchdog thread cuts the device's force once the loop
//! has completed no cycle for `watchdog_ms` (longer than the haptic period; the default 1.5 ms
//! plus its 0.25 ms check period keeps the force zero within 2 ms of the last cycle).

use crate::choice::choice;
use crate::error::{
    Check, all_finite, count_at_most, finite, invalid, non_negative, positive, positive_at_most,
};
use crate::{MAX_DURATION_S, MAX_HOLD_MS};
use serde::{Deserialize, Serialize};

/// Most steps of `[[haptic.script]]`.
pub const MAX_SCRIPT_STEPS: usize = 10_000;
/// Most waypoints of `[haptic.operator]`.
pub const MAX_WAYPOINTS: usize = 1_000;

choice! {
    /// Where the operator commands come from.
    pub enum HapticDriver in "haptic.driver" {
        /// Timed commands of `[[haptic.script]]`, no device.
        Script = "script",
        /// A simulated device held by the virtual operator.
        Sim = "sim",
        /// A C-ABI shared library (see the README).
        Plugin = "plugin",
        /// The operator commands of a recorded session, tick by tick.
        Replay = "replay",
    }
}

choice! {
    /// What the virtual operator commands, and what its waypoints are.
    pub enum OperatorMode in "haptic.operator.mode" {
        /// Waypoints are payload positions (m).
        Translation = "translation",
        /// Waypoints are payload roll-pitch-yaw (deg).
        Rotation = "rotation",
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Haptic {
    pub driver: HapticDriver,
    /// Timed operator commands (script driver); each holds until the next. Empty: no input.
    /// At most [`MAX_SCRIPT_STEPS`].
    pub script: Vec<ScriptStep>,
    /// After this long without a plant state the feedback fades to zero (ms, at most
    /// [`MAX_HOLD_MS`]).
    pub stale_ms: f64,
    /// A device timestamp that has not advanced for longer than this is a fault (ms, at most
    /// [`MAX_HOLD_MS`]).
    pub frozen_ms: f64,
    /// Realtime: a device read that takes longer is a fault (ms, at most the haptic period).
    pub read_budget_ms: f64,
    /// Realtime: no completed cycle for this long and the watchdog cuts the force (ms, longer
    /// than the haptic period, at most [`MAX_HOLD_MS`]).
    pub watchdog_ms: f64,
    /// Plugin driver: path of the shared library and the argument string passed to its open().
    pub plugin_path: String,
    pub plugin_args: String,
    /// Replay driver: the session recording (MCAP) whose operator commands are played back,
    /// tick by tick.
    pub replay_path: String,
    /// Eq. 46 scaling: (m/s) per m of device travel, (rad/s) per m; dead band (m).
    pub translation_scale: f64,
    pub rotation_scale: f64,
    pub dead_band_m: f64,
    /// Eq. 47 gains: damping k1 (N s/m), information k2 (N per m/s, N per rad/s).
    pub feedback_k1: f64,
    pub feedback_k2_translation: f64,
    pub feedback_k2_rotation: f64,
    /// Force limit (N); the device's own limit applies too.
    pub force_max: f64,
    /// Energy tank of the passivity layer: initial level and capacity (J).
    pub tank_initial_j: f64,
    pub tank_capacity_j: f64,
    pub operator: Operator,
}

impl Default for Haptic {
    fn default() -> Self {
        Self {
            driver: HapticDriver::Script,
            script: Vec::new(),
            stale_ms: 20.0,
            frozen_ms: 3.0,
            read_budget_ms: 0.5,
            watchdog_ms: 1.5,
            plugin_path: String::new(),
            plugin_args: String::new(),
            replay_path: String::new(),
            translation_scale: 10.0,
            rotation_scale: 4.0,
            dead_band_m: 0.003,
            feedback_k1: 0.5,
            feedback_k2_translation: 4.0,
            feedback_k2_rotation: 10.0,
            force_max: 3.3,
            tank_initial_j: 0.2,
            tank_capacity_j: 0.5,
            operator: Operator::default(),
        }
    }
}

impl Haptic {
    pub fn validate(&self) -> Check {
        match self.driver {
            HapticDriver::Replay if self.replay_path.trim().is_empty() => {
                return Err(invalid(
                    "haptic.replay_path",
                    format!("{:?}", self.replay_path),
                    "the replay driver needs a recording",
                ));
            }
            HapticDriver::Plugin if self.plugin_path.trim().is_empty() => {
                return Err(invalid(
                    "haptic.plugin_path",
                    format!("{:?}", self.plugin_path),
                    "the plugin driver needs a library path",
                ));
            }
            _ => {}
        }
        positive("haptic.translation_scale", self.translation_scale)?;
        positive("haptic.rotation_scale", self.rotation_scale)?;
        non_negative("haptic.dead_band_m", self.dead_band_m)?;
        non_negative("haptic.feedback_k1", self.feedback_k1)?;
        positive(
            "haptic.feedback_k2_translation",
            self.feedback_k2_translation,
        )?;
        positive("haptic.feedback_k2_rotation", self.feedback_k2_rotation)?;
        positive("haptic.force_max", self.force_max)?;
        non_negative("haptic.tank_initial_j", self.tank_initial_j)?;
        positive("haptic.tank_capacity_j", self.tank_capacity_j)?;
        if self.tank_initial_j > self.tank_capacity_j {
            return Err(invalid(
                "haptic.tank_initial_j",
                format!("{} J", self.tank_initial_j),
                format!("exceeds the capacity {} J", self.tank_capacity_j),
            ));
        }
        self.operator.validate()?;
        count_at_most(
            "haptic.script",
            self.script.len(),
            MAX_SCRIPT_STEPS,
            "steps",
        )?;
        let mut last_t = f64::NEG_INFINITY;
        for (i, st) in self.script.iter().enumerate() {
            let f = format!("haptic.script[{i}]");
            st.validate(&f)?;
            if st.t < last_t {
                return Err(invalid(
                    format!("{f}.t"),
                    st.t,
                    format!("is earlier than the step before ({last_t})"),
                ));
            }
            last_t = st.t;
        }
        positive_at_most("haptic.stale_ms", self.stale_ms, MAX_HOLD_MS, " ms")?;
        positive_at_most("haptic.frozen_ms", self.frozen_ms, MAX_HOLD_MS, " ms")?;
        positive("haptic.read_budget_ms", self.read_budget_ms)?;
        positive_at_most("haptic.watchdog_ms", self.watchdog_ms, MAX_HOLD_MS, " ms")
    }

    /// The device checks against the loop's period (`processes.haptic.period_us`).
    pub fn validate_timing(&self, period_us: f64) -> Check {
        let period_ms = period_us * 1e-3;
        if self.read_budget_ms > period_ms {
            return Err(invalid(
                "haptic.read_budget_ms",
                self.read_budget_ms,
                format!("exceeds the haptic period ({period_ms} ms)"),
            ));
        }
        if self.watchdog_ms <= period_ms {
            return Err(invalid(
                "haptic.watchdog_ms",
                self.watchdog_ms,
                format!(
                    "must exceed the haptic period ({period_ms} ms): the loop completes one \
                     cycle per period"
                ),
            ));
        }
        Ok(())
    }
}

/// The virtual operator of the sim driver (a model of the person of section 5).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Operator {
    pub mode: OperatorMode,
    /// At most [`MAX_WAYPOINTS`].
    pub waypoints: Vec<[f64; 3]>,
    /// Reaction time (s) and hand bandwidth (Hz).
    pub reaction_s: f64,
    pub bandwidth_hz: f64,
    /// Cruise rate toward the waypoint: m/s in translation, rad/s in rotation; absent: the
    /// mode's default (0.4 m/s, 0.1 rad/s, as the paper's person moved).
    pub cruise_rate: Option<f64>,
    /// How long the payload must fail to follow before the operator shrinks the formation (s).
    pub block_s: f64,
    /// Once it shrinks, it holds "shrink" at least this long (s): a person squeezes the
    /// formation clearly narrower than the gap, not only until the payload budges. 0: until it
    /// moves again.
    pub min_shrink_s: f64,
    /// How far past the point where it got free the payload must move before the operator
    /// opens the formation again (m in translation, deg in rotation); absent: 10 m / 28.6 deg.
    pub moved_on: Option<f64>,
    /// Translation: plan a route through the scene's obstacles to the waypoints, and squeeze
    /// the formation where the route needs it (false: fly the waypoints as straight legs and
    /// squeeze only when blocked).
    pub plan_route: bool,
    /// Obstacles missing from the operator's map (indices into `[[obstacles]]`): it plans
    /// without them and meets them on the way, as a person meets a door closed since the map
    /// was drawn. The avoidance and the plant know them all.
    pub unmapped: Vec<usize>,
    /// With a planned route: making less than 0.5 m of way along it for this long (s) means
    /// stuck; the operator backs off, marks the spot impassable and plans another way.
    pub stuck_s: f64,
}

impl Default for Operator {
    fn default() -> Self {
        Self {
            mode: OperatorMode::Translation,
            waypoints: Vec::new(),
            reaction_s: 0.25,
            bandwidth_hz: 2.0,
            cruise_rate: None,
            block_s: 1.0,
            min_shrink_s: 0.0,
            moved_on: None,
            plan_route: true,
            unmapped: Vec::new(),
            stuck_s: 15.0,
        }
    }
}

impl Operator {
    pub fn validate(&self) -> Check {
        count_at_most(
            "haptic.operator.waypoints",
            self.waypoints.len(),
            MAX_WAYPOINTS,
            "waypoints",
        )?;
        for (i, w) in self.waypoints.iter().enumerate() {
            all_finite(&format!("haptic.operator.waypoints[{i}]"), w)?;
        }
        positive("haptic.operator.reaction_s", self.reaction_s)?;
        positive("haptic.operator.bandwidth_hz", self.bandwidth_hz)?;
        if let Some(r) = self.cruise_rate {
            positive("haptic.operator.cruise_rate", r)?;
        }
        positive("haptic.operator.block_s", self.block_s)?;
        if self.block_s < self.reaction_s {
            return Err(invalid(
                "haptic.operator.block_s",
                format!("{} s", self.block_s),
                format!("is shorter than the reaction time {} s", self.reaction_s),
            ));
        }
        non_negative("haptic.operator.min_shrink_s", self.min_shrink_s)?;
        if let Some(d) = self.moved_on {
            positive("haptic.operator.moved_on", d)?;
        }
        positive_at_most(
            "haptic.operator.stuck_s",
            self.stuck_s,
            MAX_DURATION_S,
            " s",
        )?;
        if self.stuck_s < self.block_s {
            return Err(invalid(
                "haptic.operator.stuck_s",
                format!("{} s", self.stuck_s),
                format!("is shorter than block_s {} s", self.block_s),
            ));
        }
        Ok(())
    }

    /// Every `unmapped` index names one of the `obstacles` obstacles.
    pub fn validate_unmapped(&self, obstacles: usize) -> Check {
        count_at_most(
            "haptic.operator.unmapped",
            self.unmapped.len(),
            crate::obstacles::MAX_OBSTACLES,
            "obstacles",
        )?;
        for (i, &k) in self.unmapped.iter().enumerate() {
            if k >= obstacles {
                return Err(invalid(
                    format!("haptic.operator.unmapped[{i}]"),
                    k,
                    format!("names no obstacle: the scene has {obstacles}"),
                ));
            }
        }
        Ok(())
    }
}

/// One timed command of the script driver: rates from `t` until the next step.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ScriptStep {
    /// Start time (s, at most [`MAX_DURATION_S`]).
    pub t: f64,
    /// Payload velocity (m/s), roll-pitch-yaw rates (rad/s), elevation rate (rad/s).
    pub velocity: [f64; 3],
    pub rpy_rate: [f64; 3],
    pub elevation_rate: f64,
}

impl ScriptStep {
    /// `f` is the step's path, `haptic.script[i]`.
    fn validate(&self, f: &str) -> Check {
        non_negative(&format!("{f}.t"), self.t)?;
        if self.t > MAX_DURATION_S {
            return Err(invalid(
                format!("{f}.t"),
                self.t,
                format!("is after the longest session ({MAX_DURATION_S} s)"),
            ));
        }
        all_finite(&format!("{f}.velocity"), &self.velocity)?;
        all_finite(&format!("{f}.rpy_rate"), &self.rpy_rate)?;
        finite(&format!("{f}.elevation_rate"), self.elevation_rate)
    }
}
