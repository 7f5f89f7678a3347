//! Session configuration: one TOML file per scenario, typed and validated at start-up.
//!
//! Every field has a default (the paper's values where it gives them); unknown keys are errors.
//! [`Config::load`] parses and then [`Config::validate`]s, so a process never starts with a
//! negative mass or a deadline longer than its period. Errors ([`ConfigError`]) name the field
//! and the value. Each `[section]` lives in its own module and validates its own fields;
//! [`Config::validate`] adds the checks that span sections.
//!
//! Units: SI; angles in the file are in degrees where the key ends in `_deg`, radians elsewhere.
//! Choices spelled as strings in the file (`driver = "sim"`) are enums here.

mod choice;
mod controller;
mod convert;
mod disturbances;
mod error;
mod generator;
mod goal;
mod haptic;
mod initial;
mod inject;
mod limits;
mod link;
mod marks;
mod monitor;
mod obstacles;
mod plant;
mod processes;
mod realtime;
mod system;

pub use acts_shm_types::MAX_UAVS;
pub use controller::AnchorModel;
pub use controller::Controller;
pub use disturbances::{
    DisturbanceEvent, DisturbancePreset, DisturbanceProfile, DisturbanceQuantity,
    DisturbanceTarget, Disturbances,
};
pub use error::ConfigError;
pub use generator::{DibMetric, Generator, MAX_CABLE_SPHERES};
pub use goal::Goal;
pub use haptic::{
    Haptic, HapticDriver, MAX_SCRIPT_STEPS, MAX_WAYPOINTS, Operator, OperatorMode, ScriptStep,
};
pub use initial::Initial;
pub use inject::{Inject, InjectKind, MAX_INJECTIONS};
pub use limits::Limits;
pub use link::{Link, MAX_LINK_DELAY_MS};
pub use marks::Marks;
pub use monitor::Monitor;
pub use obstacles::{MAX_MESH_TRIANGLES, MAX_MESH_VERTICES, MAX_OBSTACLES, Obstacle};
pub use plant::{Failsafe, MAX_DT, MAX_SOLVER_ITERATIONS, MAX_SUBSTEPS, Noise, Plant};
pub use processes::{
    HAPTIC_PHASE_US, MAX_RESTARTS, MAX_STALL_MS, PLANT_PHASE_US, Processes, Timing,
};
pub use realtime::Realtime;
pub use system::{Formation, MIN_UAVS, Payload, System, Uav};

use error::{invalid, positive_at_most};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Longest session (s): one hour, some 3.6 million plant states recorded.
pub const MAX_DURATION_S: f64 = 3600.0;
/// Longest hold or stale time before a process falls back to its safe state (ms): a fallback
/// that waits longer than a second protects nothing.
pub const MAX_HOLD_MS: f64 = 1000.0;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Name of the scenario, written into the report.
    pub scenario: String,
    /// Seed of every random draw (sensor noise, disturbance frequencies and phases).
    pub seed: u64,
    /// Session length when the launcher is not given `--duration` (s, at most
    /// [`MAX_DURATION_S`]).
    pub duration_s: f64,
    pub system: System,
    pub limits: Limits,
    pub initial: Initial,
    pub controller: Controller,
    pub plant: Plant,
    pub disturbances: Disturbances,
    pub haptic: Haptic,
    pub processes: Processes,
    pub realtime: Realtime,
    pub monitor: Monitor,
    pub goal: Goal,
    /// What the session must achieve to pass (`outcome.verdict`); nothing by default.
    pub marks: Marks,
    pub generator: Generator,
    /// The station-vehicle link, impaired on purpose (studies, tests); clean by default.
    #[serde(skip_serializing_if = "Link::is_clean")]
    pub link: Link,
    /// Static obstacles (world frame): the generator avoids them, the plant measures the
    /// clearance to them and makes them solid. At most [`MAX_OBSTACLES`].
    pub obstacles: Vec<Obstacle>,
    /// Faults injected on purpose (tests and campaigns); none by default.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub inject: Vec<Inject>,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            scenario: "hover".into(),
            seed: 1,
            duration_s: 20.0,
            system: System::default(),
            limits: Limits::default(),
            initial: Initial::default(),
            controller: Controller::default(),
            plant: Plant::default(),
            disturbances: Disturbances::default(),
            haptic: Haptic::default(),
            processes: Processes::default(),
            realtime: Realtime::default(),
            monitor: Monitor::default(),
            goal: Goal::default(),
            marks: Marks::default(),
            generator: Generator::default(),
            link: Link::default(),
            obstacles: Vec::new(),
            inject: Vec::new(),
        }
    }
}

impl Config {
    /// Reads, parses and validates a config file; errors after the read name the file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text).map_err(|e| ConfigError::InFile {
            path: path.to_path_buf(),
            source: Box::new(e),
        })
    }

    /// Parses and validates TOML text.
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            // toml names unknown keys in the message; the span gives the line.
            line: e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1),
            message: e.message().to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Number of UAVs (cables).
    pub fn uavs(&self) -> usize {
        self.system.formation.count()
    }

    /// Checks every section, then what spans sections; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.scenario.trim().is_empty() {
            return Err(invalid(
                "scenario",
                format!("{:?}", self.scenario),
                "must not be empty",
            ));
        }
        positive_at_most("duration_s", self.duration_s, MAX_DURATION_S, " s")?;
        let dt = self.plant.dt;
        self.system.validate()?;
        self.limits.validate()?;
        self.system.formation.validate_elevations(&self.limits)?;
        self.initial.validate()?;
        self.limits.validate_start(&self.initial.rpy_deg)?;
        self.controller.validate()?;
        self.controller.validate_margin(&self.limits)?;
        self.plant.validate()?;
        obstacles::validate(&self.obstacles)?;
        self.disturbances.validate(self.uavs())?;
        self.haptic.validate()?;
        self.haptic
            .operator
            .validate_unmapped(self.obstacles.len())?;
        self.marks.validate(&self.goal, &self.disturbances)?;
        self.processes.validate(dt)?;
        self.haptic
            .validate_timing(self.processes.haptic.period_us)?;
        self.realtime.validate()?;
        self.monitor.validate(dt)?;
        self.generator.validate(dt)?;
        self.limits.validate_jerk(self.generator.shaping_gain)?;
        inject::validate(&self.inject)?;
        self.link.validate()?;
        self.goal.validate()
    }

    /// A stable hash of the effective configuration (FNV-1a of its TOML form), for reports.
    pub fn hash_hex(&self) -> String {
        let text = toml::to_string(self).unwrap_or_default();
        let mut h: u64 = 0xcbf29ce484222325;
        for b in text.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
        format!("{h:016x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field an invalid text is rejected for, or the whole message if it does not parse.
    fn field_of(text: &str) -> String {
        let e = Config::parse(text).unwrap_err();
        e.field().map_or_else(|| e.to_string(), str::to_string)
    }

    fn config_dir() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config")
    }

    #[test]
    fn defaults_are_valid_and_match_the_paper() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(c.uavs(), 8);
        assert_eq!(c.system.payload.mass, 1.5);
        assert_eq!(c.system.uav.mass, 0.7368);
        assert_eq!(c.limits.tension_min, 0.1);
        assert_eq!(c.limits.tension_max, 10.0);
        assert_eq!(c.controller.alpha, 0.5);
    }

    #[test]
    fn empty_file_gives_defaults() {
        assert_eq!(Config::parse("").unwrap(), Config::default());
    }

    #[test]
    fn errors_name_field_and_value() {
        let e = Config::parse("[system.payload]\nmass = -1.5\n").unwrap_err();
        assert_eq!(e.field(), Some("system.payload.mass"));
        assert_eq!(e.value(), Some("-1.5"));
        assert!(e.to_string().contains("-1.5"), "{e}");
        assert!(e.to_string().contains("system.payload.mass"), "{e}");

        let e = Config::parse("[limits]\ntension_min = 12.0\n").unwrap_err();
        assert_eq!(e.field(), Some("limits.tension_min"));
        assert!(e.to_string().contains("12"), "{e}");

        for bad in ["0.0", "-5.0", "nan"] {
            let e = Config::parse(&format!("[limits]\njerk_max = {bad}\n")).unwrap_err();
            assert_eq!(e.field(), Some("limits.jerk_max"), "{bad}: {e}");
        }
        // `inf` is the paper's shaper, with no jerk bound.
        let c = Config::parse("[limits]\njerk_max = inf\n").unwrap();
        assert_eq!(c.limits.jerk_max, f64::INFINITY);
        // Below shaping_gain x acceleration_max (5 x 0.5) the shaper overshoots the push.
        let e = Config::parse("[limits]\njerk_max = 2.0\n").unwrap_err();
        assert_eq!(e.field(), Some("limits.jerk_max"), "{e}");
        assert!(e.to_string().contains("2.5"), "{e}");
        assert!(Config::parse("[limits]\njerk_max = 2.5\n").is_ok());

        for bad in ["0.0", "-0.1", "nan"] {
            let e = Config::parse(&format!("[limits]\nrestore_rate_max = {bad}\n")).unwrap_err();
            assert_eq!(e.field(), Some("limits.restore_rate_max"), "{bad}: {e}");
        }
        assert!(Config::parse("[limits]\nrestore_rate_max = inf\n").is_ok());

        // The UAVs' separation: off by default, on with a band above its floor.
        assert_eq!(Config::default().generator.separation_max, 0.0);
        assert!(Config::parse("[generator]\nseparation_max = 0.4\n").is_ok());
        for (toml, field) in [
            ("separation_max = -0.4", "generator.separation_max"),
            ("separation_max = nan", "generator.separation_max"),
            (
                "separation_max = 0.4\nseparation_min = 0.4",
                "generator.separation_min",
            ),
            (
                "separation_max = 0.4\nseparation_min = -0.1",
                "generator.separation_min",
            ),
        ] {
            let e = Config::parse(&format!("[generator]\n{toml}\n")).unwrap_err();
            assert_eq!(e.field(), Some(field), "{toml}: {e}");
        }
        let e = Config::parse("[marks]\nmin_uav_separation_m = -0.1\n").unwrap_err();
        assert_eq!(e.field(), Some("marks.min_uav_separation_m"), "{e}");

        assert_eq!(
            field_of("[processes.haptic]\nperiod_us = 1000.0\ndeadline_us = 2000.0\n"),
            "processes.haptic.deadline_us"
        );
        assert_eq!(field_of("[controller]\nalpha = 1.5\n"), "controller.alpha");
        assert_eq!(field_of("[plant]\ndt = 0.0\n"), "plant.dt");
        let e = Config::parse(
            "[haptic.operator]\nunmapped = [1]\n[[obstacles]]\nshape = \"sphere\"\n\
             center = [5.0, 0.0, 4.0]\nradius = 1.0\n",
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("haptic.operator.unmapped[0]"));
        assert!(e.to_string().contains("has 1"), "{e}");
        assert_eq!(
            field_of("[haptic.operator]\nstuck_s = 0.5\n"),
            "haptic.operator.stuck_s"
        );
        assert_eq!(
            field_of("[realtime]\nlockstep_cpus = 3\n"),
            "realtime.lockstep_cpus"
        );
    }

    #[test]
    fn disturbance_events_are_read_and_checked_field_by_field() {
        let ev = |body: &str| format!("[[disturbances.events]]\n{body}\n");
        let ok = ev(
            "target = \"uav\"\nuav = 7\nquantity = \"torque\"\nvector = [0.0, 0.0, 0.2]\n\
             profile = \"ramp\"\nrise_s = 1.0\nstart_s = 2.0\nduration_s = 3.0",
        );
        let c = Config::parse(&ok).unwrap();
        assert_eq!(c.disturbances.events.len(), 1);
        assert_eq!(c.disturbances.end_s(), 5.0);
        assert!(c.disturbances.any());
        let base = "vector = [5.0, 0.0, 0.0]\nstart_s = 1.0\nduration_s = 2.0";
        for (body, field) in [
            (
                format!("target = \"uav\"\nuav = 8\n{base}"),
                "disturbances.events[0].uav",
            ),
            (
                format!("target = \"uav\"\n{base}"),
                "disturbances.events[0].uav",
            ),
            (
                format!("target = \"payload\"\nuav = 1\n{base}"),
                "disturbances.events[0].uav",
            ),
            (
                format!("target = \"payload\"\nprofile = \"ramp\"\n{base}"),
                "disturbances.events[0].rise_s",
            ),
            (
                format!("target = \"payload\"\nprofile = \"sinusoid\"\n{base}"),
                "disturbances.events[0].omega",
            ),
            (
                format!("target = \"payload\"\nomega = 1.0\n{base}"),
                "disturbances.events[0].omega",
            ),
            (
                "target = \"payload\"\nvector = [5.0, 0.0, 0.0]\nstart_s = 1.0\nduration_s = 0.0"
                    .into(),
                "disturbances.events[0].duration_s",
            ),
            (
                "target = \"payload\"\nvector = [5e4, 0.0, 0.0]\nstart_s = 1.0\nduration_s = 1.0"
                    .into(),
                "disturbances.events[0].vector",
            ),
        ] {
            assert_eq!(field_of(&ev(&body)), field, "{body}");
        }
        // A misspelled choice names the field and the allowed values.
        let e = Config::parse(&ev(&format!("target = \"wind\"\n{base}"))).unwrap_err();
        assert!(e.to_string().contains("payload"), "{e}");
    }

    #[test]
    fn the_roll_and_pitch_range_is_checked_and_holds_the_start() {
        assert_eq!(
            field_of("[limits]\nroll_max_deg = 90.0\n"),
            "limits.roll_max_deg"
        );
        assert_eq!(
            field_of("[limits]\npitch_max_deg = 0.0\n"),
            "limits.pitch_max_deg"
        );
        assert_eq!(
            field_of("[limits]\npitch_max_deg = 10.0\n[initial]\nrpy_deg = [0.0, 12.0, 0.0]\n"),
            "initial.rpy_deg[1]"
        );
        // Yaw has no range.
        Config::parse("[initial]\nrpy_deg = [0.0, 0.0, 170.0]\n").unwrap();
    }

    #[test]
    fn marks_and_operator_fields_are_checked() {
        // A goal mark without a goal, a recovery mark without disturbances: nothing to judge.
        assert_eq!(
            field_of("[marks]\ngoal_reached = true\n"),
            "marks.goal_reached"
        );
        assert_eq!(
            field_of("[marks]\ndisturbances_recovered = true\n"),
            "marks.disturbances_recovered"
        );
        assert_eq!(
            field_of("[marks]\nmin_clearance_m = -0.3\n"),
            "marks.min_clearance_m"
        );
        assert_eq!(
            field_of("[marks]\nmax_orientation_error_deg = 0.0\n"),
            "marks.max_orientation_error_deg"
        );
        let e = Config::parse("[haptic.operator]\nmin_shrink_s = -5.0\n").unwrap_err();
        assert_eq!(e.field(), Some("haptic.operator.min_shrink_s"));
        assert!(e.value().unwrap().contains("-5"), "{e}");
        assert_eq!(
            field_of("[haptic.operator]\nmoved_on = 0.0\n"),
            "haptic.operator.moved_on"
        );
        assert_eq!(
            field_of("[haptic.operator]\ncruise_rate = -0.1\n"),
            "haptic.operator.cruise_rate"
        );
        // Every shipped scenario parses and validates.
        for f in [
            "hover",
            "disturbances",
            "translation",
            "rotation",
            "wall",
            "passage",
            "push",
            "low-ceiling",
            "pole-forest",
        ] {
            let path = config_dir().join(format!("{f}.toml"));
            Config::load(&path).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }

    #[test]
    fn haptic_device_checks_are_validated() {
        let h = Config::default().haptic;
        assert_eq!(
            (h.frozen_ms, h.read_budget_ms, h.watchdog_ms),
            (3.0, 0.5, 1.5)
        );
        for (text, field, value) in [
            ("frozen_ms = 0.0", "haptic.frozen_ms", "0"),
            ("frozen_ms = 1000.5", "haptic.frozen_ms", "1000.5"),
            ("read_budget_ms = -0.5", "haptic.read_budget_ms", "-0.5"),
            ("read_budget_ms = nan", "haptic.read_budget_ms", "NaN"),
            // Longer than the 1 ms cycle it must fit in.
            ("read_budget_ms = 1.5", "haptic.read_budget_ms", "1.5"),
            ("watchdog_ms = 0.0", "haptic.watchdog_ms", "0"),
            ("watchdog_ms = 2000.0", "haptic.watchdog_ms", "2000"),
            // The loop beats once per 1 ms period: 1 ms would trip every cycle.
            ("watchdog_ms = 1.0", "haptic.watchdog_ms", "1"),
        ] {
            let e = Config::parse(&format!("[haptic]\n{text}\n")).unwrap_err();
            assert_eq!(e.field(), Some(field), "{text}: {e}");
            assert_eq!(e.value(), Some(value), "{text}: {e}");
            assert!(e.to_string().contains(field), "{e}");
        }
        // Against the configured period, not a fixed 1 ms.
        let slow = "[plant]\ndt = 0.002\n[processes.plant]\nperiod_us = 2000.0\ndeadline_us = 2000.0\n\
                    [processes.haptic]\nperiod_us = 2000.0\ndeadline_us = 2000.0\n";
        Config::parse(&format!(
            "{slow}[haptic]\nread_budget_ms = 1.5\nwatchdog_ms = 2.5\n"
        ))
        .unwrap();
        let e = Config::parse(&format!("{slow}[haptic]\nwatchdog_ms = 1.5\n")).unwrap_err();
        assert_eq!(e.field(), Some("haptic.watchdog_ms"));
        assert!(e.to_string().contains("2 ms"), "{e}");
        // Each command paces one generator step over one plant step: the periods match.
        let e = Config::parse("[processes.haptic]\nperiod_us = 2000.0\ndeadline_us = 2000.0\n")
            .unwrap_err();
        assert_eq!(e.field(), Some("processes.haptic.period_us"));
    }

    #[test]
    fn too_many_cables_is_rejected() {
        let pts: Vec<String> = (0..17).map(|i| format!("[{i}.0, 0.0, 0.0]")).collect();
        let text = format!(
            "[system.formation]\nattachments = [{}]\nazimuth_deg = [{}]\n",
            pts.join(", "),
            vec!["0.0"; 17].join(", ")
        );
        let e = Config::parse(&text).unwrap_err();
        assert_eq!(e.field(), Some("system.formation.attachments"));
        assert!(e.value().unwrap().contains("17"), "{e}");
        assert!(e.to_string().contains(&MAX_UAVS.to_string()), "{e}");
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let e = Config::parse("[system.payload]\nmas = 1.5\n").unwrap_err();
        let ConfigError::Parse { line, message } = &e else {
            panic!("{e:?}");
        };
        assert!(message.contains("mas"), "{e}");
        assert_eq!(*line, Some(2), "{e}");
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn nan_is_rejected() {
        let e = Config::parse("[initial]\nposition = [0.0, nan, 4.0]\n").unwrap_err();
        assert_eq!(e.field(), Some("initial.position[1]"));
    }

    #[test]
    fn shipped_scenarios_are_valid() {
        let dir = config_dir();
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.extension().is_some_and(|x| x == "toml") {
                let c = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(c.uavs(), 8, "{}", path.display());
                n += 1;
            }
        }
        assert!(n >= 2);
        let d = Config::load(&dir.join("disturbances.toml")).unwrap();
        assert_eq!(d.disturbances.preset, DisturbancePreset::Paper);
        // D4 must have ended, plus the settle time, before the session does.
        assert!(d.duration_s >= d.disturbances.end_s() + d.monitor.settle_time_s);
        // The shipped formation is the default one.
        let h = Config::load(&dir.join("hover.toml")).unwrap();
        for (a, b) in h
            .system
            .formation
            .attachments
            .iter()
            .zip(&Config::default().system.formation.attachments)
        {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn shipped_choices_parse_to_their_variants() {
        let load = |f: &str| Config::load(&config_dir().join(f)).unwrap();
        let r = load("rotation.toml");
        assert_eq!(r.haptic.driver, HapticDriver::Sim);
        assert_eq!(r.haptic.operator.mode, OperatorMode::Rotation);
        let t = load("translation.toml");
        assert_eq!(t.haptic.operator.mode, OperatorMode::Translation);
        assert_eq!(load("hover.toml").haptic.driver, HapticDriver::Script);
        assert_eq!(
            load("hover.toml").disturbances.preset,
            DisturbancePreset::None
        );
        let lp = Config::parse("[generator]\ndib_metric = \"lp\"\n").unwrap();
        assert_eq!(lp.generator.dib_metric, DibMetric::Lp);
        assert_eq!(
            Config::default().generator.dib_metric,
            DibMetric::ClosedForm
        );
    }

    #[test]
    fn choices_write_back_as_their_spelling() {
        let mut c = Config::default();
        c.haptic.driver = HapticDriver::Replay;
        c.haptic.replay_path = "x.mcap".into();
        c.haptic.operator.mode = OperatorMode::Rotation;
        c.generator.dib_metric = DibMetric::Lp;
        c.disturbances.preset = DisturbancePreset::Paper;
        let text = toml::to_string(&c).unwrap();
        for s in [
            "driver = \"replay\"",
            "mode = \"rotation\"",
            "dib_metric = \"lp\"",
            "preset = \"paper\"",
        ] {
            assert!(text.contains(s), "{s} not in\n{text}");
        }
        assert_eq!(Config::parse(&text).unwrap(), c);
    }

    #[test]
    fn unknown_choice_names_field_value_and_choices() {
        for (text, field, allowed) in [
            (
                "[haptic]\ndriver = \"joystick\"\n",
                "haptic.driver",
                "script, sim, plugin, replay",
            ),
            (
                "[haptic.operator]\nmode = \"joystick\"\n",
                "haptic.operator.mode",
                "translation, rotation",
            ),
            (
                "[generator]\ndib_metric = \"joystick\"\n",
                "generator.dib_metric",
                "closed_form, lp",
            ),
            (
                "[disturbances]\npreset = \"joystick\"\n",
                "disturbances.preset",
                "none, paper",
            ),
        ] {
            let e = Config::parse(text).unwrap_err();
            let msg = e.to_string();
            assert!(
                matches!(e, ConfigError::Parse { line: Some(2), .. }),
                "{msg}"
            );
            assert!(msg.contains(field), "{msg}");
            assert!(msg.contains("\"joystick\""), "{msg}");
            assert!(msg.contains(allowed), "{msg}");
        }
        let e = "Sim".parse::<HapticDriver>().unwrap_err();
        assert_eq!(e.field(), Some(HapticDriver::FIELD));
    }

    #[test]
    fn load_names_the_file() {
        let dir = std::env::temp_dir().join(format!("acts-config-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, "[plant]\ndt = 0.0\n").unwrap();
        let e = Config::load(&path).unwrap_err();
        assert_eq!(e.field(), Some("plant.dt"));
        assert!(e.to_string().contains("bad.toml"), "{e}");
        let e = Config::load(&dir.join("missing.toml")).unwrap_err();
        assert!(matches!(e, ConfigError::Read { .. }), "{e}");
        assert!(e.to_string().contains("missing.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn sizes_are_bounded() {
        assert_eq!(field_of("duration_s = 3600.5\n"), "duration_s");
        Config::parse("duration_s = 3600.0\n").unwrap();
        assert_eq!(field_of("[plant]\nsubsteps = 101\n"), "plant.substeps");
        assert_eq!(field_of("[plant]\nsubsteps = 0\n"), "plant.substeps");
        assert_eq!(
            field_of("[plant]\nsolver_iterations = 101\n"),
            "plant.solver_iterations"
        );
        for f in ["haptic.stale_ms", "plant.hold_ms", "controller.hold_ms"] {
            let (section, key) = f.rsplit_once('.').unwrap();
            let e = Config::parse(&format!("[{section}]\n{key} = 1000.5\n")).unwrap_err();
            assert_eq!(e.field(), Some(f));
            assert_eq!(e.value(), Some("1000.5"));
        }
        let inj = |body: &str| format!("[[inject]]\n{body}\n");
        let cfg = Config::parse(&inj(
            "process = \"controller\"\nkind = \"nan\"\nat_s = 5.0\nfor_s = 0.1",
        ))
        .unwrap();
        assert!(cfg.inject[0].active("controller", 5.05));
        assert!(!cfg.inject[0].active("controller", 5.1));
        assert!(!cfg.inject[0].active("plant", 5.05));
        assert_eq!(
            field_of(&inj(
                "process = \"monitor\"\nkind = \"nan\"\nat_s = 1.0\nfor_s = 1.0"
            )),
            "inject[0].process"
        );
        assert_eq!(
            field_of(&inj(
                "process = \"plant\"\nkind = \"garbage\"\nat_s = 1.0\nfor_s = 0.0"
            )),
            "inject[0].for_s"
        );
        assert_eq!(
            field_of(&inj("process = \"plant\"\nkind = \"nan\"\nat_s = 1.0")),
            "inject[0].for_s"
        );
        let crash = Config::parse(&inj(
            "process = \"generator\"\nkind = \"crash\"\nat_s = 2.0",
        ))
        .unwrap();
        assert!(crash.inject[0].active("generator", 50.0));
        assert!(!crash.inject[0].active("generator", 1.9));
        assert_eq!(
            field_of(&inj(
                "process = \"generator\"\nkind = \"crash\"\nat_s = 2.0\nfor_s = 1.0"
            )),
            "inject[0].for_s"
        );
        let e = field_of(&inj(
            "process = \"plant\"\nkind = \"zeros\"\nat_s = 1.0\nfor_s = 1.0",
        ));
        assert!(e.contains("inject.kind") && e.contains("\"zeros\""), "{e}");
        for v in ["0.0", "-1.0", "10.5", "nan"] {
            assert_eq!(
                field_of(&format!("[plant]\nhold_deceleration = {v}\n")),
                "plant.hold_deceleration"
            );
        }

        let steps = "[[haptic.script]]\nt = 1.0\n".repeat(MAX_SCRIPT_STEPS);
        Config::parse(&steps).unwrap();
        let e = Config::parse(&format!("{steps}[[haptic.script]]\nt = 1.0\n")).unwrap_err();
        assert_eq!(e.field(), Some("haptic.script"));
        assert!(e.to_string().contains("10001 steps"), "{e}");
        assert_eq!(
            field_of("[[haptic.script]]\nt = 4000.0\n"),
            "haptic.script[0].t"
        );

        let wps = vec!["[0.0, 0.0, 4.0]"; MAX_WAYPOINTS + 1].join(", ");
        let e = Config::parse(&format!("[haptic.operator]\nwaypoints = [{wps}]\n")).unwrap_err();
        assert_eq!(e.field(), Some("haptic.operator.waypoints"));
        assert!(e.to_string().contains("1001 waypoints"), "{e}");

        let one = "[[obstacles]]\nshape = \"sphere\"\ncenter = [9.0, 9.0, 9.0]\nradius = 0.1\n";
        let e = Config::parse(&one.repeat(MAX_OBSTACLES + 1)).unwrap_err();
        assert_eq!(e.field(), Some("obstacles"));
    }

    #[test]
    fn trimesh_indices_are_checked() {
        let e = Config::parse(
            "[[obstacles]]\nshape = \"tri_mesh\"\nvertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]\nindices = [[0, 1, 3]]\n",
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("obstacles[0].indices[0]"));
        assert_eq!(e.value(), Some("3"), "{e}");
    }

    #[test]
    fn hash_changes_with_content() {
        let a = Config::default();
        let b = Config {
            seed: 2,
            ..Default::default()
        };
        assert_ne!(a.hash_hex(), b.hash_hex());
        assert_eq!(a.hash_hex(), Config::default().hash_hex());
    }
}
