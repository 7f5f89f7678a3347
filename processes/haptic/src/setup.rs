//! Haptic parameters and drivers from a session config: the command mapping (Eq. 46), force
//! feedback (Eq. 47), the safety limits and the device watchdog, the configured device, and a
//! recording's commands for the replay driver.

use crate::driver::HapticDriver;
use crate::driver::OpenError;
use crate::feedback::FeedbackParams;
use crate::mapping::{MappingParams, Mode as DeviceMode};
use crate::operator::{OperatorParams, VirtualOperator};
use crate::param::ParamError;
use crate::plugin::LoadError;
use crate::plugin::PluginDriver;
use crate::replan::Replanner;
use crate::replay::{Replay, ReplayError};
use crate::safety::SafetyParams;
use crate::sim::{SimDevice, SimParams};
use crate::watchdog::WatchdogParams;
use acts_config::{Config, HapticDriver as Driver, OperatorMode};
use acts_generator::obstacles::{Obstacle, ObstacleSet};
use nalgebra::Vector3;

/// Why the configured device or recording could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("{0}: {1}")]
    Param(&'static str, #[source] ParamError),
    #[error(transparent)]
    Plugin(#[from] LoadError),
    #[error("haptic.driver {0:?} has no device")]
    NoDevice(&'static str),
    #[error("haptic.operator: {0}")]
    Route(#[from] crate::route::RouteError),
    #[error("haptic driver open: {0}")]
    Open(#[from] OpenError),
    #[error("haptic.operator: the replanning thread: {0}")]
    Replanner(#[source] std::io::Error),
    #[error("haptic.replay_path {path:?}: {source}")]
    ReplayRead {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("haptic.replay_path {path:?}: {source}")]
    Replay {
        path: String,
        #[source]
        source: ReplayError,
    },
    /// The obstacles the virtual operator sees.
    #[error("obstacles: {0}")]
    Obstacles(String),
}

pub fn mapping(cfg: &Config) -> MappingParams {
    let h = &cfg.haptic;
    MappingParams {
        translation_scale: Vector3::repeat(h.translation_scale),
        rotation_scale: Vector3::repeat(h.rotation_scale),
        dead_band: h.dead_band_m,
        initial_mode: match h.operator.mode {
            OperatorMode::Rotation => DeviceMode::Rotation,
            OperatorMode::Translation => DeviceMode::Translation,
        },
        ..Default::default()
    }
}

pub fn feedback(cfg: &Config) -> FeedbackParams {
    let h = &cfg.haptic;
    FeedbackParams {
        dt: cfg.processes.haptic.period_us * 1e-6,
        k1: h.feedback_k1,
        k2_translation: h.feedback_k2_translation,
        k2_rotation: h.feedback_k2_rotation,
        max_force: h.force_max,
        tank_initial: h.tank_initial_j,
        tank_capacity: h.tank_capacity_j,
        ..Default::default()
    }
}

/// `realtime`: with the read budget, which measures wall time (a lockstep session must not
/// depend on how busy the machine is).
pub fn safety(cfg: &Config, realtime: bool) -> SafetyParams {
    let h = &cfg.haptic;
    SafetyParams {
        dt: cfg.processes.haptic.period_us * 1e-6,
        stale_s: h.stale_ms * 1e-3,
        frozen_s: h.frozen_ms * 1e-3,
        read_budget_s: realtime.then_some(h.read_budget_ms * 1e-3),
        ..Default::default()
    }
}

/// The formation as the virtual operator's planner sees it, at the initial attitude (the
/// elevations and azimuths of the config are in degrees, the model's in radians).
pub fn formation_model(cfg: &Config) -> crate::route::FormationModel {
    let f = &cfg.system.formation;
    let m = f.count();
    let rpy = Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians);
    let r = nalgebra::Rotation3::from_euler_angles(rpy.x, rpy.y, rpy.z);
    crate::route::FormationModel {
        attachments: f.attachments.iter().map(|b| Vector3::from(*b)).collect(),
        lengths: (0..m).map(|i| f.cable_length_of(i)).collect(),
        elevations: (0..m).map(|i| f.elevation_of(i)).collect(),
        azimuths: (0..m).map(|i| f.azimuth_of(i)).collect(),
        anchor_offset: Vector3::from(cfg.system.uav.anchor_offset),
        half_extents: Vector3::from(cfg.system.payload.size) * 0.5,
        uav_radius: cfg.system.uav.radius,
        elevation_min: cfg.limits.elevation_min_deg.to_radians(),
        elevation_max: cfg.limits.elevation_max_deg.to_radians(),
        rotation: *r.matrix(),
    }
}

/// The planner's settings: the payload kept the scene's clearance mark from obstacles.
pub fn route_params(cfg: &Config) -> crate::route::RouteParams {
    let d = crate::route::RouteParams::default();
    crate::route::RouteParams {
        margin: cfg.marks.min_clearance_m.unwrap_or(d.margin),
        ..d
    }
}

/// The device watchdog (realtime only, like the read budget).
pub fn watchdog(cfg: &Config) -> WatchdogParams {
    WatchdogParams {
        limit_s: cfg.haptic.watchdog_ms * 1e-3,
        ..Default::default()
    }
}

/// The configured device driver, opened. `rejoin`: the process was restarted into a running
/// session, so the virtual operator resumes its route where the payload is
/// ([`VirtualOperator::resume`]) instead of starting it again. `realtime`: the virtual
/// operator plans another route on a helper thread, not inside a device cycle.
pub fn open_device(
    cfg: &Config,
    rejoin: bool,
    realtime: bool,
) -> Result<Box<dyn HapticDriver>, SetupError> {
    let h = &cfg.haptic;
    let mut d: Box<dyn HapticDriver> = match h.driver {
        Driver::Sim => {
            let o = &h.operator;
            let rotation = o.mode == OperatorMode::Rotation;
            let waypoints: Vec<Vector3<f64>> = o
                .waypoints
                .iter()
                .map(|w| {
                    let v = Vector3::from(*w);
                    if rotation { v.map(f64::to_radians) } else { v }
                })
                .collect();
            let mut op = if rotation {
                OperatorParams::rotation(waypoints.clone())
            } else {
                OperatorParams::translation(waypoints.clone())
            };
            op.dt = cfg.processes.haptic.period_us * 1e-6;
            op.mapping = mapping(cfg);
            op.reaction_time = o.reaction_s;
            op.bandwidth_hz = o.bandwidth_hz;
            if let Some(r) = o.cruise_rate {
                op.cruise_rate = r;
            }
            op.block_time = o.block_s;
            op.stuck_time = o.stuck_s;
            op.min_shrink_time = o.min_shrink_s;
            op.max_shrink_time = op.max_shrink_time.max(o.min_shrink_s);
            if let Some(d) = o.moved_on {
                op.moved_on = if rotation { d.to_radians() } else { d };
            }
            let scene = acts_generator::obstacles::ObstacleSet::from_config(&cfg.obstacles)
                .map_err(|e| SetupError::Obstacles(e.to_string()))?;
            // The person sees the scene: blocked, it squeezes the way that frees the formation.
            let mut op = VirtualOperator::new(op)
                .map_err(|e| SetupError::Param("haptic.operator", e))?
                .with_scene(scene, cfg.uavs(), cfg.system.uav.radius);
            if !rotation && o.plan_route && !cfg.obstacles.is_empty() && !waypoints.is_empty() {
                // It plans on its map: the scene without the obstacles it does not know of.
                let map: Vec<Obstacle> = cfg
                    .obstacles
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| !o.unmapped.contains(k))
                    .map(|(_, x)| Obstacle::from(x))
                    .collect();
                let scene =
                    ObstacleSet::new(&map).map_err(|e| SetupError::Obstacles(e.to_string()))?;
                let formation = formation_model(cfg);
                let params = route_params(cfg);
                let start = Vector3::from(cfg.initial.position);
                let r = crate::route::plan(&start, &waypoints, &scene, &formation, &params)?;
                tracing::info!(
                    "the virtual operator plans {} waypoint(s) over {:.1} m, {} stretch(es) \
                     squeezed",
                    r.waypoints.len(),
                    r.length(),
                    r.sections.len()
                );
                for x in &r.sections {
                    tracing::info!(
                        "  squeezed {:+.0} deg from {:.1} m to {:.1} m along the route",
                        x.offset.to_degrees(),
                        x.from,
                        x.to
                    );
                }
                let replanner =
                    Replanner::new(map, waypoints.clone(), formation.clone(), params, realtime)
                        .map_err(SetupError::Replanner)?;
                op = op.with_route(r, formation).with_replanner(replanner);
            }
            if rejoin {
                // The route starts at the initial pose, in the operator's coordinates.
                op.resume(if rotation {
                    Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians)
                } else {
                    Vector3::from(cfg.initial.position)
                });
            }
            let sim = SimParams {
                dt: cfg.processes.haptic.period_us * 1e-6,
                ..Default::default()
            };
            Box::new(
                SimDevice::with_operator(sim, op)
                    .map_err(|e| SetupError::Param("haptic sim", e))?,
            )
        }
        Driver::Plugin => {
            let args = (!h.plugin_args.is_empty()).then_some(h.plugin_args.as_str());
            Box::new(PluginDriver::load_with_args(&h.plugin_path, args)?)
        }
        other @ (Driver::Script | Driver::Replay) => {
            return Err(SetupError::NoDevice(other.as_str()));
        }
    };
    d.open()?;
    Ok(d)
}

/// The operator commands of a recording for a session of `session_ticks` ticks.
pub fn recorded_commands(path: &str, session_ticks: u64) -> Result<Replay, SetupError> {
    let bytes = std::fs::read(path).map_err(|source| SetupError::ReplayRead {
        path: path.into(),
        source,
    })?;
    let r = Replay::from_recording(&bytes, session_ticks).map_err(|source| SetupError::Replay {
        path: path.into(),
        source,
    })?;
    if let Some(e) = &r.error {
        tracing::warn!("replay: {e}; replaying what was read");
    }
    if r.dropped > 0 {
        tracing::info!(
            dropped = r.dropped,
            "replay: commands after the session's last tick {session_ticks} are not replayed"
        );
    }
    tracing::info!(
        ticks = r.ticks(),
        "replaying the operator commands of {path}"
    );
    Ok(r)
}
