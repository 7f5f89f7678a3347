//! The multibody plant of section 5: one rigid box payload, m rigid quadrotors and m rapier rope
//! joints, integrated by rapier3d-f64 0.36. Independent of the controller's model (Eqs. 16-24):
//! no model equation is evaluated here, rapier solves the constrained rigid-body dynamics.
//!
//! Frames and signs: world z up, gravity -g e3. Bodies are placed at their centres of mass.
//! Rope i joins the payload point P_b_i (payload frame) to the UAV anchor (UAV body frame,
//! offset from the UAV's centre of mass); it limits the anchor distance to rho_i and can go
//! slack. Thrust acts along body +z through the UAV's centre of mass, the torque input is in the
//! body frame; disturbance forces act at the centres of mass (world frame).
//!
//! Time: a plant step of `dt` holds the inputs (zero-order hold) and runs `substeps` rapier
//! steps of dt / substeps; the body-to-world rotation of thrust and torque is refreshed at each
//! rapier step. Each rapier step runs `solver_iterations` TGS substeps.
//!
//! Ropes: rapier rope joints (distance limit rho_i, unilateral: impulse in [0, inf)) made soft
//! (`SolverParams::rope_natural_frequency`, default 100 Hz, critically damped): each acts as a
//! stiff axial spring of stiffness m_eff (2 pi f)^2, which makes the load sharing of a
//! redundant formation (m > 6) the elastic one instead of an artefact of the solver's history.
//!
//! Tension: rapier writes back, per rope, the impulse of its distance-limit row
//! (`data.limits[LinX].impulse`) of the last TGS substep of the rapier step (the row is rebuilt,
//! impulse from zero, at every substep). The force is that impulse divided by the substep
//! length h = dt_rapier / solver_iterations: t = impulse * solver_iterations / dt_rapier. The
//! tests check it against statics for 1 to 8 iterations and 1 to 5 plant substeps (single
//! cable: t = m g to 1e-4; 8 and 7 cables: the least-squares statics solution to 1%). The
//! reported tension is the mean over the rapier steps of the plant step; it is exactly 0 when
//! the limit row applied no impulse (slack).
//!
//! Velocities are rapier's; with the default `stabilization_iterations = 0` they are the
//! position increments (with rapier's relax sweep they are not: several mm/s at rest).
//! Obstacles are fixed colliders when `physical_obstacles` is set (payload box and UAV spheres
//! collide with them, never with each other); the cables pass through obstacles.
//!
//! Non-finite inputs are rejected (the step is not taken, the state is unchanged, a counter is
//! incremented); finite inputs out of range are clamped and counted.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::{
    ImpulseJointHandle, JointAxis, RigidBodyBuilder, RigidBodyHandle, RigidBodyType,
    RopeJointBuilder, SpringCoefficients,
};
use rapier3d_f64::geometry::{ColliderBuilder, Group, InteractionGroups, InteractionTestMode};
use rapier3d_f64::math::Vector;
use rapier3d_f64::parry::mass_properties::MassProperties;
use rapier3d_f64::pipeline::PhysicsWorld;

use crate::check::{check_finite, check_vec_finite};
use crate::conv::{pose_to_r, quat_from_r, vec_from_r, vec_to_r};
use crate::error::{InputChannel, PlantError, StepError};
use crate::inputs::{Actuation, ExternalForces};
use crate::obstacles::{Clearance, ObstacleSet, cuboid_pose, mesh_vertices};
use crate::params::{INITIAL_STRETCH_TOLERANCE, PlantParams};
use crate::sensor::Sensor;
use crate::state::{InitialState, MeasuredState, PlantState};
use acts_model::Obstacle;
use acts_shm_types::MAX_UAVS;

/// Counters of input handling.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlantCounters {
    /// Plant steps taken.
    pub steps: u64,
    /// Steps rejected because of a non-finite input.
    pub rejected_steps: u64,
    /// UAV-steps whose thrust was clamped to [0, thrust_max].
    pub thrust_clamped: u64,
    /// UAV-steps whose torque was clamped to +-torque_max (any component).
    pub torque_clamped: u64,
}

/// Collision groups: moving parts (payload, UAVs) only meet obstacles, never each other.
fn moving_groups() -> InteractionGroups {
    InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And)
}

fn obstacle_groups() -> InteractionGroups {
    InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And)
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// The plant.
pub struct Plant {
    params: PlantParams,
    m: usize,
    world: PhysicsWorld,
    payload: RigidBodyHandle,
    uavs: Vec<RigidBodyHandle>,
    ropes: Vec<ImpulseJointHandle>,
    payload_pinned: bool,
    uav_pinned: [bool; MAX_UAVS],
    state: PlantState,
    sensor: Sensor,
    obstacles: ObstacleSet,
    counters: PlantCounters,
    /// Force per unit rope impulse: solver_iterations / dt_rapier.
    impulse_to_force: f64,
    failed: bool,
}

impl core::fmt::Debug for Plant {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Plant")
            .field("m", &self.m)
            .field("state", &self.state)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn validate_initial(m: usize, init: &InitialState) -> Result<(), PlantError> {
    check_vec_finite("initial.payload_position", &init.payload_position)?;
    check_quat("initial.payload_orientation", &init.payload_orientation)?;
    check_vec_finite("initial.payload_velocity", &init.payload_velocity)?;
    check_vec_finite(
        "initial.payload_angular_velocity",
        &init.payload_angular_velocity,
    )?;
    for (i, u) in init.uav.iter().enumerate().take(m) {
        check_vec_finite(&format!("initial.uav[{i}].position"), &u.position)?;
        check_quat(&format!("initial.uav[{i}].orientation"), &u.orientation)?;
        check_vec_finite(&format!("initial.uav[{i}].velocity"), &u.velocity)?;
        check_vec_finite(
            &format!("initial.uav[{i}].angular_velocity"),
            &u.angular_velocity,
        )?;
    }
    Ok(())
}

fn check_quat(field: &str, q: &UnitQuaternion<f64>) -> Result<(), PlantError> {
    for k in 0..4 {
        check_finite(field, q.coords[k])?;
    }
    if (q.coords.norm() - 1.0).abs() > 1e-9 {
        return Err(PlantError::param(
            field,
            q.coords.norm(),
            "a unit quaternion (norm 1)",
        ));
    }
    Ok(())
}

impl Plant {
    /// Builds the rapier world. Validates the parameters and the initial state, and checks that
    /// no cable starts stretched by more than 1 mm (the error names the cable).
    pub fn new(params: PlantParams, init: &InitialState) -> Result<Self, PlantError> {
        params.validate()?;
        let m = params.m();
        validate_initial(m, init)?;
        let off = params.uav.anchor_offset;
        for (i, c) in params.cables.iter().enumerate() {
            let b = init.payload_position + init.payload_orientation * c.attachment;
            let a = init.uav[i].position + init.uav[i].orientation * off;
            let d = (a - b).norm();
            if d > c.length + INITIAL_STRETCH_TOLERANCE {
                return Err(PlantError::CableOverstretched {
                    cable: i,
                    distance: d,
                    length: c.length,
                });
            }
        }
        let sensor = Sensor::new(params.sensor)?;
        let obstacles = ObstacleSet::new(&params.obstacles)?;

        let s = params.solver;
        let mut world = PhysicsWorld::new();
        // rapier's default gravity is -Y; the paper's world is z up.
        world.gravity = Vector::new(0.0, 0.0, -s.gravity);
        let dt_rapier = s.dt / s.substeps as f64;
        {
            let ip = &mut world.integration_parameters;
            ip.dt = dt_rapier;
            ip.num_solver_iterations = s.solver_iterations;
            ip.num_internal_pgs_iterations = s.pgs_iterations;
            ip.num_internal_stabilization_iterations = s.stabilization_iterations;
        }
        let physical = params.physical_obstacles && !params.obstacles.is_empty();

        // Payload: uniform box, CoM at the body origin.
        let pp = params.payload;
        let payload_body = RigidBodyBuilder::dynamic()
            .pose(pose_to_r(&init.payload_position, &init.payload_orientation))
            .linvel(vec_to_r(&init.payload_velocity))
            .angvel(vec_to_r(&init.payload_angular_velocity))
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                pp.mass,
                vec_to_r(&pp.principal_inertia()),
            ))
            .can_sleep(false)
            .build();
        let payload = world.insert_body(payload_body);
        if physical {
            let h = pp.half_extents();
            let col = ColliderBuilder::cuboid(h.x, h.y, h.z)
                .density(0.0)
                .collision_groups(moving_groups());
            world.insert_collider(col, Some(payload));
        }

        // UAVs: true inertia in the body frame, CoM at the body origin.
        let up = params.uav;
        let mut uavs = Vec::with_capacity(m);
        for u in init.uav.iter().take(m) {
            let body = RigidBodyBuilder::dynamic()
                .pose(pose_to_r(&u.position, &u.orientation))
                .linvel(vec_to_r(&u.velocity))
                .angvel(vec_to_r(&(u.orientation * u.angular_velocity)))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    up.mass,
                    vec_to_r(&up.inertia),
                ))
                .can_sleep(false)
                .build();
            let h = world.insert_body(body);
            if physical && up.radius > 0.0 {
                let col = ColliderBuilder::ball(up.radius)
                    .density(0.0)
                    .collision_groups(moving_groups());
                world.insert_collider(col, Some(h));
            }
            uavs.push(h);
        }

        // Ropes: payload point P_b_i to UAV anchor, max distance rho_i.
        let mut ropes = Vec::with_capacity(m);
        for (i, c) in params.cables.iter().enumerate() {
            let rope = RopeJointBuilder::new(c.length)
                .local_anchor1(vec_to_r(&c.attachment))
                .local_anchor2(vec_to_r(&off))
                .contacts_enabled(false)
                .softness(SpringCoefficients::new(
                    s.rope_natural_frequency,
                    s.rope_damping_ratio,
                ));
            ropes.push(world.insert_impulse_joint(payload, uavs[i], rope));
        }

        if physical {
            for o in &params.obstacles {
                let col = match o {
                    Obstacle::Cuboid {
                        center,
                        half_extents,
                        yaw,
                    } => ColliderBuilder::cuboid(half_extents.x, half_extents.y, half_extents.z)
                        .position(crate::conv::iso_to_r(&cuboid_pose(center, *yaw))),
                    Obstacle::Sphere { center, radius } => {
                        ColliderBuilder::ball(*radius).translation(vec_to_r(center))
                    }
                    Obstacle::Capsule { a, b, radius } => {
                        ColliderBuilder::capsule_from_endpoints(vec_to_r(a), vec_to_r(b), *radius)
                    }
                    Obstacle::TriMesh { vertices, indices } => {
                        ColliderBuilder::trimesh(mesh_vertices(vertices), indices.clone()).map_err(
                            |_| PlantError::param("obstacles.trimesh", 0usize, "a valid mesh"),
                        )?
                    }
                };
                world.insert_collider(col.collision_groups(obstacle_groups()), None);
            }
        }

        let mut plant = Self {
            params,
            m,
            world,
            payload,
            uavs,
            ropes,
            payload_pinned: false,
            uav_pinned: [false; MAX_UAVS],
            state: PlantState::default(),
            sensor,
            obstacles,
            counters: PlantCounters::default(),
            impulse_to_force: s.solver_iterations as f64 / dt_rapier,
            failed: false,
        };
        plant.state.m = m;
        plant.refresh_kinematics();
        Ok(plant)
    }

    /// Advances one plant step of `dt` with the inputs held. Thrust is clamped to
    /// [0, thrust_max], each torque component to +-torque_max. A non-finite input (of the first
    /// m UAVs or the payload force) rejects the step: `Err`, state unchanged.
    pub fn step(
        &mut self,
        act: &Actuation,
        ext: &ExternalForces,
    ) -> Result<&PlantState, StepError> {
        if self.failed {
            return Err(StepError::NonFiniteState);
        }
        if let Err(e) = self.check_inputs(act, ext) {
            self.counters.rejected_steps += 1;
            return Err(e);
        }
        let up = self.params.uav;
        let mut thrust = [0.0; MAX_UAVS];
        let mut torque = [Vector3::zeros(); MAX_UAVS];
        for i in 0..self.m {
            let c = &act.uav[i];
            thrust[i] = c.thrust.clamp(0.0, up.thrust_max);
            if thrust[i] != c.thrust {
                self.counters.thrust_clamped += 1;
            }
            torque[i] = c.torque.zip_map(&up.torque_max, |z, zm| z.clamp(-zm, zm));
            if torque[i] != c.torque {
                self.counters.torque_clamped += 1;
            }
        }

        let v0 = self.state.payload.velocity;
        let w0 = self.state.payload.angular_velocity;
        let mut impulse = [0.0; MAX_UAVS];
        let substeps = self.params.solver.substeps;
        for _ in 0..substeps {
            if !self.payload_pinned {
                let rb = &mut self.world.bodies[self.payload];
                rb.reset_forces(false);
                rb.reset_torques(false);
                rb.add_force(vec_to_r(&ext.payload), false);
                rb.add_torque(vec_to_r(&ext.payload_torque), false);
            }
            for i in 0..self.m {
                if self.uav_pinned[i] {
                    continue;
                }
                let rb = &mut self.world.bodies[self.uavs[i]];
                let r = *rb.rotation();
                // Thrust along body +z, torque from body to world with the current attitude.
                let f = r * Vector::new(0.0, 0.0, thrust[i]) + vec_to_r(&ext.uav[i]);
                rb.reset_forces(false);
                rb.reset_torques(false);
                rb.add_force(f, false);
                rb.add_torque(
                    r * vec_to_r(&torque[i]) + vec_to_r(&ext.uav_torque[i]),
                    false,
                );
            }
            self.world.step();
            if !self.world.quarantine().is_empty() {
                self.failed = true;
                return Err(StepError::NonFiniteState);
            }
            for (i, h) in self.ropes.iter().enumerate() {
                if let Some(j) = self.world.impulse_joints.get(*h) {
                    impulse[i] += j.data.limits[JointAxis::LinX as usize].impulse;
                }
            }
        }

        let inv_n = 1.0 / substeps as f64;
        for (c, j) in self.state.cable.iter_mut().zip(&impulse).take(self.m) {
            c.tension = (j * self.impulse_to_force * inv_n).max(0.0);
            c.slack = c.tension == 0.0;
        }
        self.counters.steps += 1;
        self.state.step += 1;
        self.state.time = self.state.step as f64 * self.params.solver.dt;
        self.refresh_kinematics();
        let p = &mut self.state.payload;
        if !(finite3(&p.position) && finite3(&p.velocity) && finite3(&p.angular_velocity)) {
            self.failed = true;
            return Err(StepError::NonFiniteState);
        }
        let inv_dt = 1.0 / self.params.solver.dt;
        p.acceleration = (p.velocity - v0) * inv_dt;
        p.angular_acceleration = (p.angular_velocity - w0) * inv_dt;
        Ok(&self.state)
    }

    fn check_inputs(&self, act: &Actuation, ext: &ExternalForces) -> Result<(), StepError> {
        if !finite3(&ext.payload) || !finite3(&ext.payload_torque) {
            return Err(StepError::NonFiniteInput {
                channel: InputChannel::PayloadForce,
                uav: None,
            });
        }
        for i in 0..self.m {
            let bad = |channel| StepError::NonFiniteInput {
                channel,
                uav: Some(i),
            };
            if !act.uav[i].thrust.is_finite() {
                return Err(bad(InputChannel::Thrust));
            }
            if !finite3(&act.uav[i].torque) {
                return Err(bad(InputChannel::Torque));
            }
            if !finite3(&ext.uav[i]) || !finite3(&ext.uav_torque[i]) {
                return Err(bad(InputChannel::UavForce));
            }
        }
        Ok(())
    }

    /// Copies poses and velocities from rapier into the state (tensions untouched).
    fn refresh_kinematics(&mut self) {
        let rb = &self.world.bodies[self.payload];
        let p = &mut self.state.payload;
        p.position = vec_from_r(rb.translation());
        p.orientation = quat_from_r(*rb.rotation());
        p.rotation = p.orientation.to_rotation_matrix().into_inner();
        p.velocity = vec_from_r(rb.linvel());
        p.angular_velocity = vec_from_r(rb.angvel());
        let off = self.params.uav.anchor_offset;
        for i in 0..self.m {
            let rb = &self.world.bodies[self.uavs[i]];
            let u = &mut self.state.uav[i];
            u.position = vec_from_r(rb.translation());
            u.orientation = quat_from_r(*rb.rotation());
            u.rotation = u.orientation.to_rotation_matrix().into_inner();
            u.velocity = vec_from_r(rb.linvel());
            u.angular_velocity = u.orientation.inverse() * vec_from_r(rb.angvel());
            u.anchor = u.position + u.orientation * off;
            let c = &mut self.state.cable[i];
            c.attachment = p.position + p.orientation * self.params.cables[i].attachment;
            c.distance = (u.anchor - c.attachment).norm();
        }
    }

    /// Ground truth after the last step (before the first step: the initial state, tensions 0).
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// A noisy measurement of the current state (advances the sensor's generator).
    pub fn measure(&mut self) -> MeasuredState {
        self.sensor.measure(
            &self.state,
            &self.params.cables,
            &self.params.uav.anchor_offset,
        )
    }

    /// Clearance of the current ground truth to the obstacles.
    pub fn clearance(&self) -> Clearance {
        self.obstacles.clearance(
            &self.state,
            &self.params.payload.half_extents(),
            self.params.uav.radius,
        )
    }

    /// The part of the current ground truth nearest an obstacle, if closer than `margin` m.
    pub fn intrusion(&self, margin: f64) -> Option<crate::obstacles::Intrusion> {
        self.obstacles.intrusion(
            &self.state,
            &self.params.payload.half_extents(),
            self.params.uav.radius,
            margin,
        )
    }

    /// The obstacles prepared for distance queries (e.g. to evaluate a measured state).
    pub fn obstacles(&self) -> &ObstacleSet {
        &self.obstacles
    }

    /// The validated parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Number of UAVs / cables m.
    pub fn m(&self) -> usize {
        self.m
    }

    /// Counters of clamped and rejected inputs.
    pub fn counters(&self) -> &PlantCounters {
        &self.counters
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Pins UAV i in place (a fixed body: zero velocity, inputs ignored), or releases it. For
    /// test rigs, e.g. anchors held by a crane.
    pub fn set_uav_pinned(&mut self, i: usize, pinned: bool) -> Result<(), PlantError> {
        if i >= self.m {
            return Err(PlantError::IndexOutOfRange {
                what: "UAV",
                index: i,
                count: self.m,
            });
        }
        self.uav_pinned[i] = pinned;
        Self::pin(&mut self.world, self.uavs[i], pinned);
        self.refresh_kinematics();
        Ok(())
    }

    /// Pins the payload in place, or releases it.
    pub fn set_payload_pinned(&mut self, pinned: bool) {
        self.payload_pinned = pinned;
        Self::pin(&mut self.world, self.payload, pinned);
        self.refresh_kinematics();
    }

    fn pin(world: &mut PhysicsWorld, h: RigidBodyHandle, pinned: bool) {
        let rb = &mut world.bodies[h];
        if pinned {
            rb.set_linvel(Vector::ZERO, false);
            rb.set_angvel(Vector::ZERO, false);
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.set_body_type(RigidBodyType::Fixed, true);
        } else {
            rb.set_body_type(RigidBodyType::Dynamic, true);
        }
    }

    /// Mechanical energy of the free (unpinned) bodies (J): kinetic (translation and rotation)
    /// plus gravitational potential m g z.
    pub fn mechanical_energy(&self) -> f64 {
        let g = self.params.solver.gravity;
        let s = &self.state;
        let mut e = 0.0;
        if !self.payload_pinned {
            let pp = &self.params.payload;
            let j = Matrix3::from_diagonal(&pp.principal_inertia());
            let w_body = s.payload.orientation.inverse() * s.payload.angular_velocity;
            e += 0.5 * pp.mass * s.payload.velocity.norm_squared()
                + 0.5 * w_body.dot(&(j * w_body))
                + pp.mass * g * s.payload.position.z;
        }
        let up = &self.params.uav;
        let j = Matrix3::from_diagonal(&up.inertia);
        for i in 0..self.m {
            if self.uav_pinned[i] {
                continue;
            }
            let u = &s.uav[i];
            e += 0.5 * up.mass * u.velocity.norm_squared()
                + 0.5 * u.angular_velocity.dot(&(j * u.angular_velocity))
                + up.mass * g * u.position.z;
        }
        e
    }
}
