//! Glue from a session config to the plant: parameters, the trimmed initial state and the
//! export of states into shared-memory samples. Used by the plant process and by in-process
//! closed-loop tests; the dynamics in [`crate::Plant`] never use the controller's equations.

use crate::{
    Actuation as PlantActuation, CableParams, InitialState, Obstacle, PayloadParams, PlantParams,
    PlantState as Truth, SensorParams, SolverParams, UavParams,
};
use acts_config::Config;
use acts_controller::tension::{TensionDistributor, TensionParams};
use acts_generator::formation::Formation;
use acts_generator::hover::HoverReference;
use acts_model::{rotation_from_rpy, wrench_matrix};
use acts_shm_types::SystemState;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};

pub fn params(cfg: &Config) -> PlantParams {
    let s = &cfg.system;
    let f = &s.formation;
    let obstacles = cfg
        .obstacles
        .iter()
        .map(|o| match o {
            acts_config::Obstacle::Cuboid {
                center,
                half_extents,
                yaw_deg,
            } => Obstacle::Cuboid {
                half_extents: Vector3::from(*half_extents),
                pose: Isometry3::from_parts(
                    Translation3::from(Vector3::from(*center)),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
                ),
            },
            acts_config::Obstacle::Sphere { center, radius } => Obstacle::Sphere {
                center: Vector3::from(*center),
                radius: *radius,
            },
            acts_config::Obstacle::Capsule { a, b, radius } => Obstacle::Capsule {
                a: Vector3::from(*a),
                b: Vector3::from(*b),
                radius: *radius,
            },
            acts_config::Obstacle::TriMesh { vertices, indices } => Obstacle::TriMesh {
                vertices: vertices.iter().map(|v| Vector3::from(*v)).collect(),
                indices: indices.clone(),
            },
        })
        .collect();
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
pub fn initial_state(cfg: &Config, p: &PlantParams) -> Result<InitialState, String> {
    let rpy = Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians);
    let pos = Vector3::from(cfg.initial.position);
    let hover = HoverReference::new(Formation::from_config(cfg), pos, rpy);
    let m = cfg.uavs();
    let r = rotation_from_rpy(&rpy);
    let f = hover.formation();
    let b: Vec<Vector3<f64>> = (0..m).map(|i| r * f.pb[i]).collect();
    let a = wrench_matrix(hover.directions(), &b).map_err(|e| format!("formation: {e:?}"))?;
    let w = Vector6::new(
        0.0,
        0.0,
        cfg.system.payload.mass * acts_model::GRAVITY,
        0.0,
        0.0,
        0.0,
    );
    let mut td = TensionDistributor::new(
        TensionParams::uniform(m, cfg.limits.tension_min, cfg.limits.tension_max)
            .with_alpha(cfg.controller.alpha),
    )
    .map_err(|e| format!("tension distribution: {e}"))?;
    let t = td.solve(&a, &w);
    if !t.feasible {
        return Err(
            "the initial formation cannot hold the payload within the tension limits".into(),
        );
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

/// The config's disturbance schedule (section 5.2 D1-D4 for `preset = "paper"`).
pub fn schedule(cfg: &Config) -> Result<crate::DisturbanceSchedule, String> {
    let m = cfg.uavs();
    if cfg.disturbances.preset == acts_config::DisturbancePreset::Paper {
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
    }
    .map_err(|e| format!("disturbances: {e}"))
}
