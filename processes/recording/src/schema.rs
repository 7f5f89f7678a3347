//! The session recording's layout: `DIR/session.mcap`, its topics, attachment and metadata.
//!
//! Contents (all written by the monitor, none by a real-time process):
//! - one channel per service, every sample with its [`Header`](acts_shm_types::Header) (`cdr`, `ros2msg` schemas from
//!   [`crate::codec`]): `/acts/haptic_command`, `/acts/reference`, `/acts/actuation`,
//!   `/acts/plant_state`, `/acts/stats/<process>`;
//! - `/acts/machine_floor`: every wake-up of the monitor's bare 1 kHz timer;
//! - `/scene`: `foxglove.SceneUpdate` at `monitor.scene_hz` per simulated second;
//! - attachment `config.toml`: the effective config (`toml::to_string` of it, so its
//!   `Config::hash_hex` is the session's `config_hash`);
//! - metadata `acts.session` (written first: scenario, mode, seed, git revision, machine, ...,
//!   and `meta_json`, the report's `meta` object) and `acts.end` (written last: how the session
//!   ended). A file without `acts.end` was cut short (monitor killed): it reads up to its last
//!   complete chunk.
//!
//! Message log time: `recording_start_unix_ns + tick * dt` for tick-stamped samples (simulated
//! time, so Foxglove plays a lockstep session at its simulated speed); the statistics, the
//! machine floor and the scene take the log time of the latest plant state. The measured
//! stamps (CLOCK_MONOTONIC) stay in each message's header.

use crate::codec;
use acts_shm_types::{Actuation, HapticCommand, PlantState, Reference};

pub const FILE_NAME: &str = "session.mcap";
pub const CONFIG_ATTACHMENT: &str = "config.toml";
pub const META_SESSION: &str = "acts.session";
pub const META_END: &str = "acts.end";
/// Version of the layout above, in `acts.session` as `format`. The sample layouts are versioned
/// by their schema text instead (see [`crate::codec`]).
pub const FORMAT: &str = "1";

pub mod topic {
    pub const HAPTIC_COMMAND: &str = "/acts/haptic_command";
    pub const REFERENCE: &str = "/acts/reference";
    pub const ACTUATION: &str = "/acts/actuation";
    pub const PLANT_STATE: &str = "/acts/plant_state";
    pub const STATS_PREFIX: &str = "/acts/stats/";
    pub const MACHINE_FLOOR: &str = "/acts/machine_floor";
    pub const SCENE: &str = "/scene";

    pub fn stats(process: &str) -> String {
        format!("{STATS_PREFIX}{process}")
    }
}

/// The schema text this version records on a sample topic (None: not a checked topic).
pub fn expected_schema(t: &str) -> Option<String> {
    Some(match t {
        topic::HAPTIC_COMMAND => codec::sample_schema::<HapticCommand>(),
        topic::REFERENCE => codec::sample_schema::<Reference>(),
        topic::ACTUATION => codec::sample_schema::<Actuation>(),
        topic::PLANT_STATE => codec::sample_schema::<PlantState>(),
        _ => return None,
    })
}
