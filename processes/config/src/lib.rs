//! Session configuration: one TOML file per scenario, typed and validated at start-up.
//!
//! Every field has a default (the paper's values where it gives them); unknown keys are errors.
//! [`Config::load`] parses and then [`Config::validate`]s, so a process never starts with a
//! negative mass or a deadline longer than its period. Errors name the field and the value.
//!
//! Units: SI; angles in the file are in degrees where the key ends in `_deg`, radians elsewhere.

mod convert;

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// Capacity of the shared-memory samples (`acts_shm_types::MAX_UAVS`).
pub const MAX_UAVS: usize = 16;

#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// Dotted path of the offending field, e.g. `system.payload.mass`.
    pub field: String,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "config field `{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for ConfigError {}

fn err(field: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.into(),
        message: message.into(),
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Name of the scenario, written into the report.
    pub scenario: String,
    /// Seed of every random draw (sensor noise, disturbance frequencies and phases).
    pub seed: u64,
    /// Session length when the launcher is not given `--duration`.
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
    /// Static obstacles (world frame): the generator avoids them, the plant measures the
    /// clearance to them and makes them solid.
    pub obstacles: Vec<Obstacle>,
}

/// The shared-control generator (sections 4.1.2, 4.2, App. A).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Generator {
    /// Potential U (Fig. 4b): zero beyond delta_max, unbounded toward delta_min (m of surface
    /// clearance), numerically capped at u_max (m/s); gain k of the FIRAS form.
    pub delta_min: f64,
    pub delta_max: f64,
    pub potential_gain: f64,
    pub potential_max: f64,
    /// Shapes of Fig. 4a: payload spheres (radius, m), spheres per cable and their radius.
    pub payload_sphere_radius: f64,
    pub cable_spheres: u32,
    pub cable_sphere_radius: f64,
    /// DIB thresholds (Eqs. 33-34) and metric: `closed_form` (Eq. 32) or `lp` (the force along
    /// d that keeps the rest of the wrench at gravity compensation).
    pub eps_trn: f64,
    pub eps_rot: f64,
    pub dib_metric: String,
    /// Input shaping (App. A): low-pass time constant (s), tracking gains k_r, k_eta (1/s).
    pub shaping_time_constant_s: f64,
    pub shaping_gain: f64,
    /// Internal motions tracking (Eq. 30) gains and the omega_obs derivative filter (s).
    pub k_eta: f64,
    pub k_alpha: f64,
    pub derivative_time_constant_s: f64,
}

impl Default for Generator {
    fn default() -> Self {
        Self {
            delta_min: 0.3,
            delta_max: 1.0,
            potential_gain: 0.02,
            potential_max: 5.0,
            payload_sphere_radius: 0.235,
            cable_spheres: 5,
            cable_sphere_radius: 0.05,
            eps_trn: 0.92,
            eps_rot: 0.88,
            dib_metric: "closed_form".into(),
            shaping_time_constant_s: 0.1,
            shaping_gain: 5.0,
            k_eta: 2.0,
            k_alpha: 2.0,
            derivative_time_constant_s: 0.02,
        }
    }
}

/// The marks a scenario is held to (section 5 and the issues' acceptance); each one absent or
/// false is not judged. The monitor writes each judged mark and the verdict into the outcome.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Marks {
    /// The goal of `[goal]` is reached.
    pub goal_reached: bool,
    /// Every cable and UAV stays at least this far from every obstacle (m; the paper: 0.3).
    pub min_clearance_m: Option<f64>,
    /// Every measured tension stays within `[limits.tension_min, limits.tension_max]` at every
    /// tick (ground truth).
    pub tensions_within_limits: bool,
    /// Largest payload orientation error to its reference (deg).
    pub max_orientation_error_deg: Option<f64>,
    /// RMS payload position error to its reference (m).
    pub max_rms_position_error_m: Option<f64>,
    /// No body touches an obstacle.
    pub no_collisions: bool,
    /// The DIB is active at least once.
    pub dib_active: bool,
    /// The operator's first "shrink" falls in a DIB interval, and that interval ends before the
    /// session does: the squeeze released the block (5.1.1).
    pub dib_released_after_shrink: bool,
    /// Every disturbance phase of `[disturbances]` is back within the settle bounds.
    pub disturbances_recovered: bool,
}

/// Where the operator must bring the payload (sections 5.1.1, 5.1.2); empty for hover.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Goal {
    /// Centre of the goal box (m); absent: no position goal.
    pub position: Option<[f64; 3]>,
    pub half_extents: [f64; 3],
    /// Goal orientation (deg); absent: no orientation goal.
    pub rpy_deg: Option<[f64; 3]>,
    pub orientation_tolerance_deg: f64,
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
            obstacles: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct System {
    pub payload: Payload,
    pub uav: Uav,
    pub formation: Formation,
}

/// Box payload of uniform density (section 5).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Payload {
    pub mass: f64,
    /// Box edge lengths (m).
    pub size: [f64; 3],
}

impl Default for Payload {
    fn default() -> Self {
        Self {
            mass: 1.5,
            size: [0.6, 0.6, 0.2],
        }
    }
}

impl Payload {
    /// Principal inertia of a uniform box about its centre (kg m^2).
    pub fn inertia(&self) -> [f64; 3] {
        let [a, b, c] = self.size;
        let k = self.mass / 12.0;
        [
            k * (b * b + c * c),
            k * (a * a + c * c),
            k * (a * a + b * b),
        ]
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Uav {
    pub mass: f64,
    /// True principal inertia (the plant's), section 5.
    pub inertia: [f64; 3],
    /// The controller's, slightly wrong, inertia (section 5).
    pub controller_inertia: [f64; 3],
    /// Cable anchor in the UAV body frame: below the centre of mass, as in Fig. 9a.
    pub anchor_offset: [f64; 3],
    /// Collective thrust limit (N).
    pub thrust_max: f64,
    /// Body torque limit per axis (N m).
    pub torque_max: f64,
    /// Radius of the sphere that stands for the UAV in clearance checks (m).
    pub radius: f64,
}

impl Default for Uav {
    fn default() -> Self {
        Self {
            mass: 0.7368,
            inertia: [0.005095, 0.005217, 0.009955],
            controller_inertia: [0.005131, 0.005185, 0.009955],
            anchor_offset: [0.0, 0.0, -0.05],
            thrust_max: 20.0,
            torque_max: 0.5,
            radius: 0.25,
        }
    }
}

/// Desired formation N_des in the payload frame (Eq. 26) and where the cables attach.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Formation {
    /// Attachment points P_b_i in the payload frame (m); their number is the number of UAVs.
    pub attachments: Vec<[f64; 3]>,
    /// Cable lengths rho_i (m); one value applies to all cables.
    pub cable_length: Vec<f64>,
    /// Elevation P_eta_i (deg); one value applies to all cables, or one per cable.
    pub elevation_deg: Vec<f64>,
    /// Azimuth P_alpha_i (deg), one per cable.
    pub azimuth_deg: Vec<f64>,
}

impl Default for Formation {
    fn default() -> Self {
        // 8 cables, azimuths 45 deg apart, elevations alternating 38/42 deg (UAVs >= 1.06 m
        // apart with 2 m cables). Radial cables give no yaw torque ((b_i x n_i)_z = 0 when b_i
        // and n_i point the same way), so each attachment on the top face sits 35 deg off its
        // cable's azimuth, alternately ahead and behind. The offset also decouples a lateral
        // force from the moment it makes 0.1 m above the CoM: the tension distribution stays off
        // its 0.1 N bound up to 7.4 N lateral (4.8 N at a 20 deg offset; D2 needs 5 N).
        // Condition number 8.8; the elevation split keeps crossing cables >= 1.4 cm apart.
        let pts: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let off = if i % 2 == 0 { 35.0 } else { -35.0 };
                let th = (45.0 * i as f64 + off).to_radians();
                [0.28 * th.cos(), 0.28 * th.sin(), 0.1]
            })
            .collect();
        let azimuth_deg = (0..8).map(|i| 45.0 * i as f64).collect();
        let elevation_deg = (0..8)
            .map(|i| if i % 2 == 0 { 38.0 } else { 42.0 })
            .collect();
        Self {
            attachments: pts,
            cable_length: vec![2.0],
            elevation_deg,
            azimuth_deg,
        }
    }
}

impl Formation {
    pub fn count(&self) -> usize {
        self.attachments.len()
    }
    fn per_cable(v: &[f64], i: usize) -> f64 {
        if v.len() == 1 { v[0] } else { v[i] }
    }
    pub fn cable_length_of(&self, i: usize) -> f64 {
        Self::per_cable(&self.cable_length, i)
    }
    pub fn elevation_of(&self, i: usize) -> f64 {
        Self::per_cable(&self.elevation_deg, i).to_radians()
    }
    pub fn azimuth_of(&self, i: usize) -> f64 {
        Self::per_cable(&self.azimuth_deg, i).to_radians()
    }
}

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
    pub angular_velocity_max: f64,
    pub angular_acceleration_max: f64,
    pub elevation_rate_max: f64,
    pub elevation_acceleration_max: f64,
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
            angular_velocity_max: 0.3,
            angular_acceleration_max: 0.3,
            elevation_rate_max: 0.15,
            elevation_acceleration_max: 0.3,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    pub position: [f64; 3],
    pub rpy_deg: [f64; 3],
}

impl Default for Initial {
    fn default() -> Self {
        Self {
            position: [0.0, 0.0, 4.0],
            rpy_deg: [0.0; 3],
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Controller {
    /// Tension distribution target t_tilde = t_min + alpha (t_max - t_min) (Eq. 39).
    pub alpha: f64,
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
    /// After this long without fresh inputs the controller commands its safe state.
    pub hold_ms: f64,
}

impl Default for Controller {
    fn default() -> Self {
        Self {
            alpha: 0.5,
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
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Plant {
    /// Physics step (s); the plant publishes one state per step.
    pub dt: f64,
    pub substeps: u32,
    pub solver_iterations: u32,
    pub noise: Noise,
    /// Without fresh actuation for this long the simulated UAVs fall back to hover thrust.
    pub hold_ms: f64,
}

impl Default for Plant {
    fn default() -> Self {
        Self {
            dt: 0.001,
            substeps: 1,
            solver_iterations: 4,
            noise: Noise::default(),
            hold_ms: 50.0,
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

/// Static obstacle (world frame).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "snake_case")]
pub enum Obstacle {
    Cuboid {
        center: [f64; 3],
        half_extents: [f64; 3],
        #[serde(default)]
        yaw_deg: f64,
    },
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
    /// Triangle mesh (walls, floors, terrain): vertices (m) and triangles as vertex indices.
    /// A closed mesh is a solid; an open one a two-sided surface.
    TriMesh {
        vertices: Vec<[f64; 3]>,
        indices: Vec<[u32; 3]>,
    },
}

impl Obstacle {
    /// The shape's name as the config spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            Obstacle::Cuboid { .. } => "cuboid",
            Obstacle::Sphere { .. } => "sphere",
            Obstacle::Capsule { .. } => "capsule",
            Obstacle::TriMesh { .. } => "tri_mesh",
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbances {
    /// `none` or `paper` (D1-D4 of section 5.2).
    pub preset: String,
    /// When D1 starts (s).
    pub start_s: f64,
    /// Length of each of D1-D4 (s).
    pub phase_s: f64,
    /// Quiet time between them (s), 5 s in the paper.
    pub gap_s: f64,
}

impl Default for Disturbances {
    fn default() -> Self {
        Self {
            preset: "none".into(),
            start_s: 5.0,
            phase_s: 10.0,
            gap_s: 5.0,
        }
    }
}

impl Disturbances {
    /// End time of the last phase, 0 without disturbances.
    pub fn end_s(&self) -> f64 {
        if self.preset == "paper" {
            self.start_s + 4.0 * self.phase_s + 3.0 * self.gap_s
        } else {
            0.0
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Haptic {
    /// Device driver: `script` (timed commands below, no device), `sim` (simulated device held
    /// by the virtual operator), `plugin` (a C-ABI shared library, see the README) or `replay`
    /// (the operator commands of a recorded session).
    pub driver: String,
    /// Timed operator commands (script driver); each holds until the next. Empty: no input.
    pub script: Vec<ScriptStep>,
    /// After this long without a plant state the feedback fades to zero (ms).
    pub stale_ms: f64,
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
            driver: "script".into(),
            script: Vec::new(),
            stale_ms: 20.0,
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

/// The virtual operator of the sim driver (a model of the person of section 5).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Operator {
    /// `translation` (waypoints are payload positions, m) or `rotation` (roll-pitch-yaw, deg).
    pub mode: String,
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
}

impl Default for Operator {
    fn default() -> Self {
        Self {
            mode: "translation".into(),
            waypoints: Vec::new(),
            reaction_s: 0.25,
            bandwidth_hz: 2.0,
            cruise_rate: None,
            block_s: 1.0,
            min_shrink_s: 0.0,
            moved_on: None,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ScriptStep {
    /// Start time (s).
    pub t: f64,
    pub velocity: [f64; 3],
    pub rpy_rate: [f64; 3],
    pub elevation_rate: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Processes {
    pub haptic: Timing,
    pub generator: Timing,
    pub controller: Timing,
    pub plant: Timing,
}

/// Period and deadline of one process (us). The deadline counts from the cycle's release
/// (its timer instant, or the publish time of the input that woke it).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Timing {
    pub period_us: f64,
    pub deadline_us: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            period_us: 1000.0,
            deadline_us: 1000.0,
        }
    }
}

/// Real-time options: applied when asked and permitted; the report says which were in force.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Realtime {
    /// SCHED_FIFO priority for the timed loops (haptic, plant); 0 leaves SCHED_OTHER.
    pub fifo_priority: i32,
    pub mlockall: bool,
    /// CPU for the timed loops; -1 leaves the affinity alone.
    pub cpu: i32,
    /// Timer slack in ns (the kernel's default is 50 us).
    pub timer_slack_ns: u64,
    /// Hold /dev/cpu_dma_latency at 0 (keeps the CPU out of deep idle).
    pub cpu_dma_latency: bool,
    /// Sleep until this long before the deadline, then spin (us); 0 disables.
    pub spin_us: f64,
}

impl Default for Realtime {
    fn default() -> Self {
        Self {
            fifo_priority: 0,
            mlockall: false,
            cpu: -1,
            timer_slack_ns: 1,
            cpu_dma_latency: false,
            spin_us: 0.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Monitor {
    /// How often processes publish their running statistics (ms).
    pub stats_interval_ms: f64,
    /// Hover accuracy the outcome checks after each disturbance ends (m, deg) and how fast (s).
    pub settle_position_m: f64,
    pub settle_orientation_deg: f64,
    pub settle_time_s: f64,
    /// Record every sample of the session into DIR/session.mcap.
    pub record: bool,
    /// Serve the live view (Foxglove WebSocket protocol) on 127.0.0.1 at this port; absent: off.
    pub live_port: Option<u16>,
    /// Rate of the 3D scene channel, per simulated second (Hz).
    pub scene_hz: f64,
}

impl Default for Monitor {
    fn default() -> Self {
        Self {
            stats_interval_ms: 100.0,
            settle_position_m: 0.02,
            settle_orientation_deg: 1.0,
            settle_time_s: 5.0,
            record: true,
            live_port: None,
            scene_hz: 30.0,
        }
    }
}

impl Config {
    /// Reads, parses and validates a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("<file>", format!("cannot read {}: {e}", path.display())))?;
        Self::parse(&text).map_err(|mut e| {
            e.message = format!("{} (in {})", e.message, path.display());
            e
        })
    }

    /// Parses and validates TOML text.
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            // toml names unknown keys in the message; the span gives the line.
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            err(
                line.map_or("<toml>".to_string(), |l| format!("<line {l}>")),
                msg,
            )
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Number of UAVs (cables).
    pub fn uavs(&self) -> usize {
        self.system.formation.count()
    }

    /// Checks every field; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(err(field, format!("{v} is not a finite number")))
            }
        }
        fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
            finite(field, v)?;
            if v > 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("{v} must be positive")))
            }
        }
        fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
            finite(field, v)?;
            if v >= 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("{v} must not be negative")))
            }
        }
        fn all_finite(field: &str, v: &[f64]) -> Result<(), ConfigError> {
            for (i, x) in v.iter().enumerate() {
                finite(&format!("{field}[{i}]"), *x)?;
            }
            Ok(())
        }
        fn all_positive(field: &str, v: &[f64]) -> Result<(), ConfigError> {
            for (i, x) in v.iter().enumerate() {
                positive(&format!("{field}[{i}]"), *x)?;
            }
            Ok(())
        }

        if self.scenario.trim().is_empty() {
            return Err(err("scenario", "must not be empty"));
        }
        positive("duration_s", self.duration_s)?;

        let s = &self.system;
        positive("system.payload.mass", s.payload.mass)?;
        all_positive("system.payload.size", &s.payload.size)?;
        positive("system.uav.mass", s.uav.mass)?;
        all_positive("system.uav.inertia", &s.uav.inertia)?;
        all_positive("system.uav.controller_inertia", &s.uav.controller_inertia)?;
        all_finite("system.uav.anchor_offset", &s.uav.anchor_offset)?;
        positive("system.uav.torque_max", s.uav.torque_max)?;
        positive("system.uav.radius", s.uav.radius)?;
        positive("system.uav.thrust_max", s.uav.thrust_max)?;
        if s.uav.thrust_max <= s.uav.mass * 9.81 {
            return Err(err(
                "system.uav.thrust_max",
                format!(
                    "{} N cannot lift the UAV's own weight ({:.3} N)",
                    s.uav.thrust_max,
                    s.uav.mass * 9.81
                ),
            ));
        }

        let f = &s.formation;
        let m = f.count();
        if m == 0 {
            return Err(err("system.formation.attachments", "no cables given"));
        }
        if m > MAX_UAVS {
            return Err(err(
                "system.formation.attachments",
                format!("{m} cables exceed the capacity of {MAX_UAVS}"),
            ));
        }
        if m < 6 {
            return Err(err(
                "system.formation.attachments",
                format!("{m} cables cannot control the payload's 6-DoF pose (at least 6)"),
            ));
        }
        for (i, a) in f.attachments.iter().enumerate() {
            all_finite(&format!("system.formation.attachments[{i}]"), a)?;
        }
        for (name, v, need) in [
            ("cable_length", &f.cable_length, "1 or one per cable"),
            ("elevation_deg", &f.elevation_deg, "1 or one per cable"),
        ] {
            if !(v.len() == 1 || v.len() == m) {
                return Err(err(
                    format!("system.formation.{name}"),
                    format!("{} values given, need {need} ({m})", v.len()),
                ));
            }
        }
        if f.azimuth_deg.len() != m {
            return Err(err(
                "system.formation.azimuth_deg",
                format!(
                    "{} values given, need one per cable ({m})",
                    f.azimuth_deg.len()
                ),
            ));
        }
        all_positive("system.formation.cable_length", &f.cable_length)?;
        all_finite("system.formation.azimuth_deg", &f.azimuth_deg)?;

        let l = &self.limits;
        non_negative("limits.tension_min", l.tension_min)?;
        positive("limits.tension_max", l.tension_max)?;
        if l.tension_min >= l.tension_max {
            return Err(err(
                "limits.tension_min",
                format!(
                    "{} must be below limits.tension_max = {}",
                    l.tension_min, l.tension_max
                ),
            ));
        }
        finite("limits.elevation_min_deg", l.elevation_min_deg)?;
        finite("limits.elevation_max_deg", l.elevation_max_deg)?;
        if !(0.0 < l.elevation_min_deg
            && l.elevation_min_deg < l.elevation_max_deg
            && l.elevation_max_deg < 90.0)
        {
            return Err(err(
                "limits.elevation_min_deg",
                format!(
                    "need 0 < elevation_min_deg ({}) < elevation_max_deg ({}) < 90: \
                     0 and 90 deg are singular (Fig. 7)",
                    l.elevation_min_deg, l.elevation_max_deg
                ),
            ));
        }
        for (i, e) in f.elevation_deg.iter().enumerate() {
            if !(l.elevation_min_deg..=l.elevation_max_deg).contains(e) {
                return Err(err(
                    format!("system.formation.elevation_deg[{i}]"),
                    format!(
                        "{e} is outside limits [{}, {}]",
                        l.elevation_min_deg, l.elevation_max_deg
                    ),
                ));
            }
        }
        positive("limits.velocity_max", l.velocity_max)?;
        positive("limits.acceleration_max", l.acceleration_max)?;
        positive("limits.angular_velocity_max", l.angular_velocity_max)?;
        positive(
            "limits.angular_acceleration_max",
            l.angular_acceleration_max,
        )?;
        positive("limits.elevation_rate_max", l.elevation_rate_max)?;
        positive(
            "limits.elevation_acceleration_max",
            l.elevation_acceleration_max,
        )?;

        all_finite("initial.position", &self.initial.position)?;
        all_finite("initial.rpy_deg", &self.initial.rpy_deg)?;

        let c = &self.controller;
        finite("controller.alpha", c.alpha)?;
        if !(0.0..=1.0).contains(&c.alpha) {
            return Err(err(
                "controller.alpha",
                format!("{} must be in [0, 1]", c.alpha),
            ));
        }
        all_positive("controller.payload_kp", &c.payload_kp)?;
        all_positive("controller.payload_kd", &c.payload_kd)?;
        positive("controller.uav_kp", c.uav_kp)?;
        positive("controller.uav_kd", c.uav_kd)?;
        all_positive("controller.attitude_kp", &c.attitude_kp)?;
        all_positive("controller.attitude_kd", &c.attitude_kd)?;
        positive("controller.max_tilt_deg", c.max_tilt_deg)?;
        if c.max_tilt_deg >= 90.0 {
            return Err(err(
                "controller.max_tilt_deg",
                format!("{} must be below 90", c.max_tilt_deg),
            ));
        }
        positive("controller.hold_ms", c.hold_ms)?;

        let p = &self.plant;
        positive("plant.dt", p.dt)?;
        if p.dt > 0.01 {
            return Err(err(
                "plant.dt",
                format!("{} s is too coarse (max 0.01)", p.dt),
            ));
        }
        if p.substeps == 0 {
            return Err(err("plant.substeps", "0 must be at least 1"));
        }
        if p.solver_iterations == 0 {
            return Err(err("plant.solver_iterations", "0 must be at least 1"));
        }
        non_negative("plant.noise.position", p.noise.position)?;
        non_negative("plant.noise.velocity", p.noise.velocity)?;
        non_negative("plant.noise.attitude_deg", p.noise.attitude_deg)?;
        non_negative("plant.noise.angular_velocity", p.noise.angular_velocity)?;
        non_negative("plant.noise.tension", p.noise.tension)?;
        positive("plant.hold_ms", p.hold_ms)?;
        for (i, o) in self.obstacles.iter().enumerate() {
            let f = format!("obstacles[{i}]");
            match o {
                Obstacle::Cuboid {
                    center,
                    half_extents,
                    yaw_deg,
                } => {
                    all_finite(&format!("{f}.center"), center)?;
                    all_positive(&format!("{f}.half_extents"), half_extents)?;
                    finite(&format!("{f}.yaw_deg"), *yaw_deg)?;
                }
                Obstacle::Sphere { center, radius } => {
                    all_finite(&format!("{f}.center"), center)?;
                    positive(&format!("{f}.radius"), *radius)?;
                }
                Obstacle::Capsule { a, b, radius } => {
                    all_finite(&format!("{f}.a"), a)?;
                    all_finite(&format!("{f}.b"), b)?;
                    positive(&format!("{f}.radius"), *radius)?;
                }
                Obstacle::TriMesh { vertices, indices } => {
                    for (k, v) in vertices.iter().enumerate() {
                        all_finite(&format!("{f}.vertices[{k}]"), v)?;
                    }
                    if indices.is_empty() {
                        return Err(err(format!("{f}.indices"), "no triangle given"));
                    }
                    for (k, t) in indices.iter().enumerate() {
                        if let Some(bad) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                            return Err(err(
                                format!("{f}.indices[{k}]"),
                                format!("{bad} is not a vertex index (0..{})", vertices.len()),
                            ));
                        }
                    }
                }
            }
        }

        let d = &self.disturbances;
        if !matches!(d.preset.as_str(), "none" | "paper") {
            return Err(err(
                "disturbances.preset",
                format!("unknown preset {:?} (none, paper)", d.preset),
            ));
        }
        non_negative("disturbances.start_s", d.start_s)?;
        positive("disturbances.phase_s", d.phase_s)?;
        non_negative("disturbances.gap_s", d.gap_s)?;

        let h = &self.haptic;
        if !matches!(h.driver.as_str(), "script" | "sim" | "plugin" | "replay") {
            return Err(err(
                "haptic.driver",
                format!(
                    "unknown driver {:?} (script, sim, plugin, replay)",
                    h.driver
                ),
            ));
        }
        if h.driver == "replay" && h.replay_path.trim().is_empty() {
            return Err(err(
                "haptic.replay_path",
                "the replay driver needs a recording",
            ));
        }
        if h.driver == "plugin" && h.plugin_path.trim().is_empty() {
            return Err(err(
                "haptic.plugin_path",
                "the plugin driver needs a library path",
            ));
        }
        positive("haptic.translation_scale", h.translation_scale)?;
        positive("haptic.rotation_scale", h.rotation_scale)?;
        non_negative("haptic.dead_band_m", h.dead_band_m)?;
        non_negative("haptic.feedback_k1", h.feedback_k1)?;
        positive("haptic.feedback_k2_translation", h.feedback_k2_translation)?;
        positive("haptic.feedback_k2_rotation", h.feedback_k2_rotation)?;
        positive("haptic.force_max", h.force_max)?;
        non_negative("haptic.tank_initial_j", h.tank_initial_j)?;
        positive("haptic.tank_capacity_j", h.tank_capacity_j)?;
        if h.tank_initial_j > h.tank_capacity_j {
            return Err(err(
                "haptic.tank_initial_j",
                format!(
                    "{} J exceeds the capacity {} J",
                    h.tank_initial_j, h.tank_capacity_j
                ),
            ));
        }
        let o = &h.operator;
        if !matches!(o.mode.as_str(), "translation" | "rotation") {
            return Err(err(
                "haptic.operator.mode",
                format!("unknown mode {:?} (translation, rotation)", o.mode),
            ));
        }
        for (i, w) in o.waypoints.iter().enumerate() {
            all_finite(&format!("haptic.operator.waypoints[{i}]"), w)?;
        }
        positive("haptic.operator.reaction_s", o.reaction_s)?;
        positive("haptic.operator.bandwidth_hz", o.bandwidth_hz)?;
        if let Some(r) = o.cruise_rate {
            positive("haptic.operator.cruise_rate", r)?;
        }
        positive("haptic.operator.block_s", o.block_s)?;
        if o.block_s < o.reaction_s {
            return Err(err(
                "haptic.operator.block_s",
                format!(
                    "{} s is shorter than the reaction time {} s",
                    o.block_s, o.reaction_s
                ),
            ));
        }
        let k = &self.marks;
        if let Some(d) = k.min_clearance_m {
            non_negative("marks.min_clearance_m", d)?;
        }
        if let Some(d) = k.max_orientation_error_deg {
            positive("marks.max_orientation_error_deg", d)?;
        }
        if let Some(d) = k.max_rms_position_error_m {
            positive("marks.max_rms_position_error_m", d)?;
        }
        if k.goal_reached && self.goal.position.is_none() && self.goal.rpy_deg.is_none() {
            return Err(err(
                "marks.goal_reached",
                "is set but [goal] has neither a position nor an orientation",
            ));
        }
        if k.disturbances_recovered && self.disturbances.preset == "none" {
            return Err(err(
                "marks.disturbances_recovered",
                "is set but disturbances.preset is \"none\"",
            ));
        }
        non_negative("haptic.operator.min_shrink_s", o.min_shrink_s)?;
        if let Some(d) = o.moved_on {
            positive("haptic.operator.moved_on", d)?;
        }
        let mut last_t = f64::NEG_INFINITY;
        for (i, st) in h.script.iter().enumerate() {
            let f = format!("haptic.script[{i}]");
            non_negative(&format!("{f}.t"), st.t)?;
            if st.t < last_t {
                return Err(err(
                    format!("{f}.t"),
                    format!("{} is earlier than the step before ({last_t})", st.t),
                ));
            }
            last_t = st.t;
            all_finite(&format!("{f}.velocity"), &st.velocity)?;
            all_finite(&format!("{f}.rpy_rate"), &st.rpy_rate)?;
            finite(&format!("{f}.elevation_rate"), st.elevation_rate)?;
        }
        positive("haptic.stale_ms", h.stale_ms)?;

        for (name, t) in [
            ("haptic", &self.processes.haptic),
            ("generator", &self.processes.generator),
            ("controller", &self.processes.controller),
            ("plant", &self.processes.plant),
        ] {
            positive(&format!("processes.{name}.period_us"), t.period_us)?;
            positive(&format!("processes.{name}.deadline_us"), t.deadline_us)?;
            if t.deadline_us > t.period_us {
                return Err(err(
                    format!("processes.{name}.deadline_us"),
                    format!(
                        "{} is longer than the period ({} us)",
                        t.deadline_us, t.period_us
                    ),
                ));
            }
        }
        let plant_period = self.processes.plant.period_us;
        if (plant_period - p.dt * 1e6).abs() > 1e-6 {
            return Err(err(
                "processes.plant.period_us",
                format!(
                    "{plant_period} must equal plant.dt ({} us): the plant publishes one state per step",
                    p.dt * 1e6
                ),
            ));
        }

        let r = &self.realtime;
        if !(0..=99).contains(&r.fifo_priority) {
            return Err(err(
                "realtime.fifo_priority",
                format!("{} must be in 0..=99", r.fifo_priority),
            ));
        }
        non_negative("realtime.spin_us", r.spin_us)?;
        positive("monitor.stats_interval_ms", self.monitor.stats_interval_ms)?;
        positive("monitor.settle_position_m", self.monitor.settle_position_m)?;
        positive(
            "monitor.settle_orientation_deg",
            self.monitor.settle_orientation_deg,
        )?;
        positive("monitor.settle_time_s", self.monitor.settle_time_s)?;
        positive("monitor.scene_hz", self.monitor.scene_hz)?;
        if self.monitor.scene_hz * p.dt > 1.0 {
            return Err(err(
                "monitor.scene_hz",
                format!(
                    "{} Hz is faster than the plant ({} Hz)",
                    self.monitor.scene_hz,
                    1.0 / p.dt
                ),
            ));
        }
        if let Some(port) = self.monitor.live_port
            && port < 1024
        {
            return Err(err(
                "monitor.live_port",
                format!("{port} must be in 1024..=65535"),
            ));
        }
        let gen_ = &self.generator;
        positive("generator.delta_min", gen_.delta_min)?;
        positive("generator.delta_max", gen_.delta_max)?;
        if gen_.delta_min >= gen_.delta_max {
            return Err(err(
                "generator.delta_min",
                format!(
                    "{} must be below generator.delta_max = {}",
                    gen_.delta_min, gen_.delta_max
                ),
            ));
        }
        positive("generator.potential_gain", gen_.potential_gain)?;
        positive("generator.potential_max", gen_.potential_max)?;
        positive(
            "generator.payload_sphere_radius",
            gen_.payload_sphere_radius,
        )?;
        if !(1..=16).contains(&gen_.cable_spheres) {
            return Err(err(
                "generator.cable_spheres",
                format!("{} must be in 1..=16", gen_.cable_spheres),
            ));
        }
        positive("generator.cable_sphere_radius", gen_.cable_sphere_radius)?;
        for (f, v) in [
            ("generator.eps_trn", gen_.eps_trn),
            ("generator.eps_rot", gen_.eps_rot),
        ] {
            finite(f, v)?;
            if !(0.0 < v && v < 1.0) {
                return Err(err(f, format!("{v} must be in (0, 1)")));
            }
        }
        if !matches!(gen_.dib_metric.as_str(), "closed_form" | "lp") {
            return Err(err(
                "generator.dib_metric",
                format!("unknown metric {:?} (closed_form, lp)", gen_.dib_metric),
            ));
        }
        positive(
            "generator.shaping_time_constant_s",
            gen_.shaping_time_constant_s,
        )?;
        positive("generator.shaping_gain", gen_.shaping_gain)?;
        if gen_.shaping_gain * p.dt > 1.0 {
            return Err(err(
                "generator.shaping_gain",
                format!("{} 1/s times plant.dt must not exceed 1", gen_.shaping_gain),
            ));
        }
        positive("generator.k_eta", gen_.k_eta)?;
        positive("generator.k_alpha", gen_.k_alpha)?;
        positive(
            "generator.derivative_time_constant_s",
            gen_.derivative_time_constant_s,
        )?;
        let g = &self.goal;
        if let Some(p) = &g.position {
            all_finite("goal.position", p)?;
            all_positive("goal.half_extents", &g.half_extents)?;
        }
        if let Some(r) = &g.rpy_deg {
            all_finite("goal.rpy_deg", r)?;
            positive(
                "goal.orientation_tolerance_deg",
                g.orientation_tolerance_deg,
            )?;
        }
        Ok(())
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

    fn field_of(text: &str) -> String {
        Config::parse(text).unwrap_err().field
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
        assert_eq!(e.field, "system.payload.mass");
        assert!(e.message.contains("-1.5"), "{e}");

        let e = Config::parse("[limits]\ntension_min = 12.0\n").unwrap_err();
        assert_eq!(e.field, "limits.tension_min");
        assert!(e.to_string().contains("12"), "{e}");

        assert_eq!(
            field_of("[processes.haptic]\nperiod_us = 1000.0\ndeadline_us = 2000.0\n"),
            "processes.haptic.deadline_us"
        );
        assert_eq!(field_of("[controller]\nalpha = 1.5\n"), "controller.alpha");
        assert_eq!(field_of("[plant]\ndt = 0.0\n"), "plant.dt");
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
        assert_eq!(e.field, "haptic.operator.min_shrink_s");
        assert!(e.message.contains("-5"), "{e}");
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
        ] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../config")
                .join(format!("{f}.toml"));
            Config::load(&path).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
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
        assert_eq!(e.field, "system.formation.attachments");
        assert!(e.message.contains("17"), "{e}");
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let e = Config::parse("[system.payload]\nmas = 1.5\n").unwrap_err();
        assert!(e.message.contains("mas"), "{e}");
        assert!(e.field.contains("line 2"), "{e}");
    }

    #[test]
    fn nan_is_rejected() {
        let e = Config::parse("[initial]\nposition = [0.0, nan, 4.0]\n").unwrap_err();
        assert_eq!(e.field, "initial.position[1]");
    }

    #[test]
    fn shipped_scenarios_are_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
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
        assert_eq!(d.disturbances.preset, "paper");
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
    fn trimesh_indices_are_checked() {
        let e = Config::parse(
            "[[obstacles]]\nshape = \"tri_mesh\"\nvertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]\nindices = [[0, 1, 3]]\n",
        )
        .unwrap_err();
        assert_eq!(e.field, "obstacles[0].indices[0]");
        assert!(e.message.contains('3'), "{e}");
    }

    #[test]
    fn box_inertia() {
        let p = Payload {
            mass: 12.0,
            size: [1.0, 2.0, 3.0],
        };
        assert_eq!(p.inertia(), [13.0, 10.0, 5.0]);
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
