//! Glue from a session config to the plant: parameters, the trimmed initial state and the
//! export of states into shared-memory samples. Used by the plant process and by in-process
//! closed-loop tests; the dynamics in [`crate::Plant`] never use the controller's equations.

use crate::{
    Actuation as PlantActuation, CableParams, InitialState, PayloadParams, PlantError, PlantParams,
    PlantState as Truth, SensorParams, SolverParams, UavParams,
};
use acts_config::Config;
use acts_model::tension::{TensionDistributor, TensionParamError, TensionParams};
use acts_model::{Formation, ModelError, Obstacle, wrench_matrix};
use acts_shm_types::SystemState;
use nalgebra::{UnitQuaternion, Vector3};

/// Why the session's initial state or disturbance schedule could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The formation's wrench matrix (a cable of zero length or too many cables).
    #[error("formation: {0}")]
    Formation(#[from] ModelError),
    /// The tension limits or `controller.alpha`.
    #[error("tension distribution: {0}")]
    Tension(#[from] TensionParamError),
    /// No tensions within the limits hold the payload in the initial formation.
    #[error("the initial formation cannot hold the payload within the tension limits")]
    Untrimmable,
    /// The disturbance schedule.
    #[error("disturbances: {0}")]
    Disturbances(#[source] PlantError),
}

/// The config's desired formation N_des.
fn formation(cfg: &Config) -> Formation {
    Formation::from(&cfg.system.formation)
}

pub fn params(cfg: &Config) -> PlantParams {
    let s = &cfg.system;
    let f = &s.formation;
    let obstacles = cfg.obstacles.iter().map(Obstacle::from).collect();
    let n = &cfg.plant.noise;
    PlantParams {
        payload: PayloadParams {
            mass: s.payload.mass,
            size: Vector3::from(s.payload.size),
        },
        uav: UavParams {
            mass: s.uav.mass,
            inertia: Vector3::from(s.uav.inertia),
            anchor_offset: Vector3::from(s.uav.anchor_offset),
            radius: s.uav.radius,
            thrust_max: s.uav.thrust_max,
            torque_max: Vector3::repeat(s.uav.torque_max),
        },
        cables: (0..f.count())
            .map(|i| CableParams {
                attachment: Vector3::from(f.attachments[i]),
                length: f.cable_length_of(i),
            })
            .collect(),
        solver: SolverParams {
            dt: cfg.plant.dt,
            substeps: cfg.plant.substeps as usize,
            solver_iterations: cfg.plant.solver_iterations as usize,
            ..Default::default()
        },
        sensor: SensorParams {
            position: n.position,
            velocity: n.velocity,
            orientation: n.attitude_deg.to_radians(),
            angular_velocity: n.angular_velocity,
            tension: n.tension,
            seed: cfg.seed,
            ..Default::default()
        },
        obstacles,
        ..Default::default()
    }
}

/// The session starts trimmed on the generator's initial reference: payload at rest at its
/// initial pose, cables along N_des, each UAV tilted so that its thrust carries its weight and
/// the hover tension of its cable (the tension distribution's answer for gravity compensation).
/// This is an initial condition only; the dynamics never use the controller's equations.
pub fn initial_state(cfg: &Config, p: &PlantParams) -> Result<InitialState, SetupError> {
    let rpy = Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians);
    let pos = Vector3::from(cfg.initial.position);
    let hover = formation(cfg).hover(&pos, &rpy);
    let m = cfg.uavs();
    let a = wrench_matrix(hover.directions(), hover.attachments())?;
    let w = acts_model::gravity_wrench(cfg.system.payload.mass);
    let mut td = TensionDistributor::new(
        TensionParams::uniform(m, cfg.limits.tension_min, cfg.limits.tension_max)
            .with_alpha(cfg.controller.alpha),
    )?;
    let t = td.solve(&a, &w);
    if !t.feasible {
        return Err(SetupError::Untrimmable);
    }
    let mut init = InitialState {
        payload_position: pos,
        payload_orientation: UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
        ..Default::default()
    };
    for i in 0..m {
        let thrust = Vector3::z() * cfg.system.uav.mass * acts_model::GRAVITY
            + hover.directions()[i] * t.tensions[i];
        let fz = thrust.norm();
        let roll = (-thrust.y / fz).asin();
        let pitch = thrust.x.atan2(thrust.z);
        let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        init.uav[i].orientation = q;
        init.uav[i].position = hover.anchors()[i] - q * p.uav.anchor_offset;
    }
    Ok(init)
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

pub fn export(s: &Truth, out: &mut SystemState) {
    out.payload_position = s.payload.position.into();
    out.payload_orientation = quat(&s.payload.orientation);
    out.payload_velocity = s.payload.velocity.into();
    out.payload_angular_velocity = s.payload.angular_velocity.into();
    for i in 0..s.m {
        out.uav_position[i] = s.uav[i].position.into();
        out.uav_orientation[i] = quat(&s.uav[i].orientation);
        out.uav_velocity[i] = s.uav[i].velocity.into();
        out.uav_angular_velocity[i] = s.uav[i].angular_velocity.into();
        out.tension[i] = s.cable[i].tension;
    }
}

/// Level hover thrust carrying the UAV and its share of the payload: the fallback command.
pub fn hover_thrust(cfg: &Config) -> f64 {
    cfg.system.uav.mass * acts_model::GRAVITY
        + cfg.system.payload.mass * acts_model::GRAVITY / cfg.uavs() as f64
}

/// Uniform hover thrust actuation for the config's UAVs.
pub fn hover_actuation(cfg: &Config) -> PlantActuation {
    PlantActuation::uniform_thrust(cfg.uavs(), hover_thrust(cfg))
}

/// The config's disturbance schedule: section 5.2's D1-D4 for `preset = "paper"`, then the
/// config's own `[[disturbances.events]]`.
pub fn schedule(cfg: &Config) -> Result<crate::DisturbanceSchedule, SetupError> {
    let m = cfg.uavs();
    let preset = if cfg.disturbances.preset == acts_config::DisturbancePreset::Paper {
        crate::DisturbanceSchedule::paper_d1_d4(
            m,
            &crate::PaperScheduleParams {
                start: cfg.disturbances.start_s,
                phase_duration: cfg.disturbances.phase_s,
                gap: cfg.disturbances.gap_s,
                seed: cfg.seed,
                ..Default::default()
            },
        )
    } else {
        crate::DisturbanceSchedule::empty(m)
    };
    preset
        .and_then(|s| s.with(cfg.disturbances.events.iter().map(event).collect()))
        .map_err(SetupError::Disturbances)
}

/// One `[[disturbances.events]]` entry as the plant applies it (validated by the config).
fn event(e: &acts_config::DisturbanceEvent) -> crate::Event {
    use acts_config::{DisturbanceProfile as P, DisturbanceQuantity as Q, DisturbanceTarget as T};
    crate::Event {
        target: match e.target {
            T::Payload => crate::Target::Payload,
            T::Uavs => crate::Target::AllUavs,
            T::Uav => crate::Target::Uav(e.uav.unwrap_or(0)),
        },
        quantity: match e.quantity {
            Q::Force => crate::Quantity::Force,
            Q::Torque => crate::Quantity::Torque,
        },
        profile: match e.profile {
            P::Step => crate::Profile::Step,
            P::Ramp => crate::Profile::Ramp {
                rise: e.rise_s.unwrap_or(f64::NAN),
            },
            P::Sinusoid => crate::Profile::Sinusoid {
                omega: e.omega.unwrap_or(f64::NAN),
                phase: e.phase.unwrap_or(0.0),
            },
            P::Gust => crate::Profile::Gust,
        },
        amplitude: e.vector.into(),
        start: e.start_s,
        end: e.end_s(),
    }
}
