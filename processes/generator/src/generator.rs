//! One generator cycle (Fig. 5): operator command -> obstacle inputs (Eqs. 27-28) -> DIB
//! (Eqs. 31-34) -> input shaping (Eqs. 48-49) -> internal motions (Eqs. 29-30) -> anchor
//! references (Eq. 2, Prop. 1).
//!
//! The obstacle inputs and the DIB are evaluated on the generator's own reference (x_ref,
//! N_ref): the reference is what the controller tracks to millimetres, and using it keeps
//! sensor noise out of the potential and the DIB ratio (a noisy ratio would chatter around
//! eps). The obstacle inputs are also evaluated on the measured system
//! ([`Generator::step_measured`]); where the measured system is nearer an obstacle than the
//! reference by more than tracking error, its repulsion counts: a push toward a wall moves
//! the real system and not the reference, and must be answered too. N_des follows the
//! operator's shaped elevation, so a shrunk formation is the new desired one (the DIB compares
//! against it).

use crate::anchors::{AnchorError, AnchorReferences, anchor_references_from};
use crate::avoidance::{Clearance, ObstacleAvoidance};
use crate::dib::{CapabilityMetric, Dib, DibInput, DibParams};
use crate::formation::Formation;
use crate::internal::{ElevationSetpoint, InternalError, InternalMotions, InternalParams};
use crate::obstacles::{InputError, ObstacleError, ObstacleSet, SystemShapes, SystemShapesParams};
use crate::potential::{Potential, PotentialParams};
use crate::shaping::{ElevationParams, ElevationShaper, ReferenceShaper, ShaperParams};
use acts_config::{Config, DibMetric};
use acts_model::tension::{TensionDistributor, TensionParams};
use acts_model::{
    MAX_CABLES, ModelError, ParamError, PayloadMotion, direction_from_angles, rotation_from_rpy,
    world_acceleration_from_rpy, world_rates_from_rpy_rates, wrench_matrix,
};
use acts_model::{angles_from_direction, rpy_from_rotation, rpy_rates_from_world_rates};
use acts_shm_types::{HapticCommand, PayloadReference, Reference, SystemState};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3, Vector6};

pub struct Generator {
    m: usize,
    formation: Formation,
    avoidance: ObstacleAvoidance,
    dib: Dib,
    position: ReferenceShaper,
    attitude: ReferenceShaper,
    elevation: [ElevationShaper; MAX_CABLES],
    internal: InternalMotions,
    anchors: AnchorReferences,
    /// Cable anchor in the UAV body frame (m): where a measured cable starts.
    anchor_offset: Vector3<f64>,
    /// The tension headroom guard, when on.
    headroom: Option<HeadroomGuard>,
    /// The last cycle's clearance, the smaller of the reference's and the measured system's
    /// (diagnostics).
    pub clearance: Clearance,
}

/// The tension headroom guard: a push passes only while the deformed formation N_ref can
/// carry the payload through the acceleration the push asks for with at least `ratio` of the
/// room to the tension bounds that the desired formation N_des keeps for it.
struct HeadroomGuard {
    dist: TensionDistributor,
    /// Cables in the formation.
    m: usize,
    /// Payload mass (kg).
    mass: f64,
    /// The shaper's acceleration bound (m/s^2): a push may ask for that much.
    accel_max: f64,
    ratio: f64,
}

impl HeadroomGuard {
    fn new(
        m: usize,
        limits: &acts_config::Limits,
        mass: f64,
        ratio: f64,
    ) -> Result<Self, GeneratorError> {
        let p = TensionParams::uniform(m, limits.tension_min, limits.tension_max);
        Ok(Self {
            dist: TensionDistributor::new(p).map_err(GeneratorError::Headroom)?,
            m,
            mass,
            accel_max: limits.acceleration_max,
            ratio,
        })
    }

    /// The cables' wrench on the payload while the shaper accelerates it at its bound along
    /// `push` (Eq. 35 at the reference with the payload's origin at its centre of mass: no
    /// moment).
    fn wrench(&self, push: &Vector3<f64>) -> Vector6<f64> {
        let a = push.try_normalize(1e-12).unwrap_or_else(Vector3::zeros) * self.accel_max;
        let mut w = acts_model::gravity_wrench(self.mass);
        w.fixed_rows_mut::<3>(0).axpy(self.mass, &a, 1.0);
        w
    }

    /// The smallest room (N) of the distribution of `wrench` over the cables of `a` to the
    /// tension bounds; 0 when it is infeasible.
    fn room(&mut self, a: &acts_model::WrenchMatrix, wrench: &Vector6<f64>) -> f64 {
        let (lo, hi) = (self.dist.params().t_min, self.dist.params().t_max);
        let o = self.dist.solve(a, wrench);
        if !o.feasible {
            return 0.0;
        }
        (0..self.m)
            .map(|i| (o.tensions[i] - lo[i]).min(hi[i] - o.tensions[i]))
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
    }

    /// Whether the push `push` must be blocked for the cables' sake.
    fn blocks(
        &mut self,
        push: &Vector3<f64>,
        a_ref: &acts_model::WrenchMatrix,
        a_des: &acts_model::WrenchMatrix,
    ) -> bool {
        let w = self.wrench(push);
        let (r_ref, r_des) = (self.room(a_ref, &w), self.room(a_des, &w));
        r_des > 0.0 && r_ref < self.ratio * r_des
    }
}

/// How far (m) the measured system must be nearer an obstacle than the reference before its
/// repulsion starts to count, and by how much more it counts fully. The controller tracks the
/// reference within a few cm in the shipped scenarios (the lag of a moving system, sensor
/// noise); the paper's 5 N push moves the payload 8-15 cm (D1-D2). Below the band the
/// avoidance is the reference's alone, so swings and noise do not enter the internal motions.
const MEASURED_BAND_M: (f64, f64) = (0.05, 0.10);

/// The weight of the measured repulsion: 0 while the measured clearance `real` is within
/// the band's start of the reference's `plan`, 1 beyond its end, linear between.
fn measured_weight(plan: f64, real: f64) -> f64 {
    let nearer = plan - real;
    if nearer.is_nan() {
        // Both out of range (inf - inf): nothing pushes either.
        return 0.0;
    }
    let (lo, hi) = MEASURED_BAND_M;
    ((nearer - lo) / (hi - lo)).clamp(0.0, 1.0)
}

/// Why a generator could not be built from a config; names the config section.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeneratorError {
    /// An obstacle of the scenario.
    #[error(transparent)]
    Obstacle(#[from] ObstacleError),
    /// A parameter of one stage (`shapes`, `potential`, `DIB`, shaping, ...).
    #[error("generator {stage}: {source}")]
    Param {
        /// The stage.
        stage: &'static str,
        /// The parameter.
        source: ParamError,
    },
    /// The elevation shaping of one cable.
    #[error("generator elevation shaping, cable {cable}: {source}")]
    Elevation {
        /// Cable index.
        cable: usize,
        /// The parameter.
        source: ParamError,
    },
    /// The internal motions generator.
    #[error("generator {0}")]
    Internal(#[from] InternalError),
    /// The tension distribution of the headroom guard.
    #[error("tension headroom guard: {0}")]
    Headroom(acts_model::tension::TensionParamError),
}

/// Why one cycle produced no reference (the previous one should be held). `Copy`: no
/// allocation per cycle.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The obstacle inputs (Eqs. 27-28).
    #[error("obstacle inputs: {0}")]
    ObstacleInputs(#[from] InputError),
    /// The wrench matrices of the DIB.
    #[error("wrench matrix: {0}")]
    WrenchMatrix(#[from] ModelError),
    /// The internal motions (Eqs. 29-30).
    #[error("{0}")]
    Internal(#[from] InternalError),
    /// The anchor references (Eq. 2).
    #[error("anchor references: {0}")]
    Anchors(#[from] AnchorError),
    /// A measured elevation the shaper refuses while joining a running session.
    #[error("rejoin: {0}")]
    Rejoin(ParamError),
}

fn param(stage: &'static str) -> impl Fn(ParamError) -> GeneratorError {
    move |source| GeneratorError::Param { stage, source }
}

impl Generator {
    pub fn from_config(cfg: &Config) -> Result<Self, GeneratorError> {
        let g = &cfg.generator;
        let l = &cfg.limits;
        let dt = cfg.plant.dt;
        let formation = crate::formation::from_config(cfg);
        let m = formation.m;
        let set = ObstacleSet::from_config(&cfg.obstacles)?;
        let shapes = SystemShapes::new(&SystemShapesParams {
            payload_radius: g.payload_sphere_radius,
            cable_spheres: g.cable_spheres as usize,
            cable_radius: g.cable_sphere_radius,
            uav_radius: cfg.system.uav.radius,
            ..Default::default()
        })
        .map_err(param("shapes"))?;
        let potential = Potential::new(PotentialParams {
            gain: g.potential_gain,
            delta_min: g.delta_min,
            delta_max: g.delta_max,
            u_max: g.potential_max,
        })
        .map_err(param("potential"))?;
        let mut avoidance = ObstacleAvoidance::new(set, shapes, potential);
        if g.separation_max > 0.0 {
            avoidance = avoidance.with_separation(
                Potential::new(PotentialParams {
                    gain: g.potential_gain,
                    delta_min: g.separation_min,
                    delta_max: g.separation_max,
                    u_max: g.potential_max,
                })
                .map_err(param("separation potential"))?,
            );
        }
        let dib = Dib::new(DibParams {
            m,
            t_min: l.tension_min,
            t_max: l.tension_max,
            eps_trn: g.eps_trn,
            eps_rot: g.eps_rot,
            metric: match g.dib_metric {
                DibMetric::Lp => CapabilityMetric::BalancedLp,
                DibMetric::ClosedForm => CapabilityMetric::ClosedForm,
            },
            payload_mass: cfg.system.payload.mass,
            ..Default::default()
        })
        .map_err(param("DIB"))?;
        let p0 = Vector3::from(cfg.initial.position);
        let rpy0 = Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians);
        let position = ReferenceShaper::new(
            ShaperParams {
                dt,
                tau: g.shaping_time_constant_s,
                k_r: g.shaping_gain,
                v_max: l.velocity_max,
                a_max: l.acceleration_max,
                x_max: Vector3::repeat(f64::INFINITY),
                j_max: l.jerk_max,
            },
            p0,
        )
        .map_err(param("translation shaping"))?;
        let attitude = ReferenceShaper::new(
            ShaperParams {
                dt,
                tau: g.shaping_time_constant_s,
                k_r: g.shaping_gain,
                v_max: l.angular_velocity_max,
                a_max: l.angular_acceleration_max,
                x_max: Vector3::new(
                    l.roll_max_deg.to_radians(),
                    l.pitch_max_deg.to_radians(),
                    f64::INFINITY,
                ),
                // The rotations are slow (0.3 rad/s^2) and no failure was traced to their
                // jerk: Eq. 48 as printed.
                j_max: f64::INFINITY,
            },
            rpy0,
        )
        .map_err(param("rotation shaping"))?;
        let ep = ElevationParams {
            dt,
            tau: g.shaping_time_constant_s,
            k_eta: g.shaping_gain,
            eta_min: l.elevation_min_deg.to_radians(),
            eta_max: l.elevation_max_deg.to_radians(),
            rate_max: l.elevation_rate_max,
            accel_max: l.elevation_acceleration_max,
        };
        // The operator's squeeze offsets every elevation alike (4.1.1), so each cable's range is
        // the common offset's: the squeeze stops for all once one cable reaches a limit, and the
        // formation keeps its shape (clamped one by one, a 38/42 deg split went to 70/70 and
        // came back 40/40).
        let (down, up) =
            crate::formation::squeeze_range(&formation.elevation[..m], ep.eta_min, ep.eta_max);
        let range = |e: f64| ElevationParams {
            eta_min: e - down,
            eta_max: e + up,
            ..ep
        };
        let mut elevation = [ElevationShaper::new(ep, formation.elevation[0])
            .map_err(param("elevation shaping"))?; MAX_CABLES];
        for i in 0..m {
            let e = formation.elevation[i];
            elevation[i] = ElevationShaper::new(range(e), e)
                .map_err(|source| GeneratorError::Elevation { cable: i, source })?;
        }
        let internal = InternalMotions::from_formation(
            InternalParams {
                k_eta: g.k_eta,
                k_alpha: g.k_alpha,
                dt,
                derivative_time_constant: g.derivative_time_constant_s,
                // From rest, a cable turns in no faster than the operator's squeeze may.
                obstacle_ramp_acceleration: l.elevation_acceleration_max,
                restore_rate_max: l.restore_rate_max,
                ..Default::default()
            },
            &formation,
            &rotation_from_rpy(&rpy0),
        )?;
        let headroom = if g.tension_headroom_ratio > 0.0 {
            Some(HeadroomGuard::new(
                m,
                l,
                cfg.system.payload.mass,
                g.tension_headroom_ratio,
            )?)
        } else {
            None
        };
        Ok(Self {
            m,
            formation,
            avoidance,
            dib,
            position,
            attitude,
            elevation,
            internal,
            anchors: AnchorReferences::default(),
            anchor_offset: Vector3::from(cfg.system.uav.anchor_offset),
            clearance: Clearance::default(),
            headroom,
        })
    }

    /// Joins a running session (a restart, or after its references went unused): the
    /// reference starts where the measured system is and moves as it moves, instead of at the
    /// config's initial state or where the reference stood, so the controller sees no jump in
    /// pose or velocity; the shaping then brakes or follows the operator within its limits.
    /// Payload pose and rates from `tracked`, the reference the controller tracked last (its
    /// own braking hold while ours were missing), where there is one: the reference goes on
    /// from what the vehicles were asked to do, not from the measurement, whose transients and
    /// noise (a payload swinging out of a brake) would otherwise become the reference's
    /// motion. From `x` otherwise (the vehicles flew their on-board hold). Each cable's
    /// direction N_ref from its measured attachment point B_i = p + R P_b_i to its UAV's
    /// anchor.
    ///
    /// The shaped elevations of N_des are the operator's squeeze, not the cables' measured
    /// elevations: those also hold the avoidance's deflection, which N_ref carries and the
    /// avoidance would add again (a cable deflected by a wall would be pushed twice as far).
    /// With `restarted` false (our state is intact: the plant held, or a gap) they are kept.
    /// After a restart they are rebuilt from `x` as the squeeze every cable shares
    /// ([`common_squeeze`]), moving at the shared elevation rate, so a squeeze under way goes
    /// on.
    pub fn rejoin(
        &mut self,
        x: &SystemState,
        tracked: Option<&PayloadReference>,
        restarted: bool,
    ) -> Result<(), StepError> {
        let (p, rm, n) = self.measured_cables(x);
        let omega = Vector3::from(x.payload_angular_velocity);
        let (p_ref, v_ref, rpy_ref, omega_ref) = match tracked {
            Some(t) => (
                Vector3::from(t.position),
                Vector3::from(t.velocity),
                Vector3::from(t.rpy),
                Vector3::from(t.angular_velocity),
            ),
            None => (
                p,
                Vector3::from(x.payload_velocity),
                rpy_from_rotation(&rm),
                omega,
            ),
        };
        self.position.reset(p_ref, v_ref);
        // At the roll-pitch-yaw singularity (pitch +-90 deg) there are no rates: at rest.
        let rpy_rate =
            rpy_rates_from_world_rates(&rpy_ref, &omega_ref).unwrap_or_else(Vector3::zeros);
        self.attitude.reset(rpy_ref, rpy_rate);
        let mut squeeze = [0.0; MAX_CABLES];
        let mut squeeze_rate = [0.0; MAX_CABLES];
        for c in 0..self.m {
            let arm = rm * self.formation.pb[c];
            let (eta, _) = angles_from_direction(&(rm.transpose() * n[c]));
            // Elevation rate: the unit direction's rate (anchor velocity minus the attachment
            // point's) in the payload frame, whose z component is cos(eta) eta_dot.
            let len = n[c].norm().max(1e-9);
            let u = n[c] / len;
            let rel = Vector3::from(x.uav_velocity[c])
                - (Vector3::from(x.payload_velocity) + omega.cross(&arm));
            let u_dot = (rel - u * u.dot(&rel)) / len;
            let u_dot_b = rm.transpose() * (u_dot - omega.cross(&u));
            squeeze[c] = eta - self.formation.elevation[c];
            squeeze_rate[c] = u_dot_b.z / eta.cos().max(1e-3);
        }
        if restarted {
            let s = common_squeeze(&mut squeeze[..self.m]);
            let s_dot = common_squeeze(&mut squeeze_rate[..self.m]);
            for c in 0..self.m {
                let e = &mut self.elevation[c];
                let (lo, hi, rate) = (e.params().eta_min, e.params().eta_max, e.params().rate_max);
                let eta = (self.formation.elevation[c] + s).clamp(lo, hi);
                let eta_dot = if s_dot.is_finite() {
                    s_dot.clamp(-rate, rate)
                } else {
                    0.0
                };
                // At a limit it may only move away from it.
                let eta_dot = if (eta <= lo && eta_dot < 0.0) || (eta >= hi && eta_dot > 0.0) {
                    0.0
                } else {
                    eta_dot
                };
                e.reset(eta, eta_dot).map_err(StepError::Rejoin)?;
            }
        }
        // A restarted process starts its obstacle ramp again (its state is gone); one that
        // kept its state goes on with the obstacle rates it had.
        if restarted {
            self.internal.reset(&n[..self.m])?;
        } else {
            self.internal.redirect(&n[..self.m])?;
        }
        Ok(())
    }

    /// One cycle: the operator command in, the reference (with diagnostics) out, the
    /// obstacle inputs from the reference alone.
    pub fn step(&mut self, cmd: &HapticCommand, out: &mut Reference) -> Result<(), StepError> {
        self.step_measured(cmd, None, out)
    }

    /// The measured configuration: payload position and rotation, and each cable's vector
    /// (not normalised: its measured length) from its attachment point B_i = p + R P_b_i to
    /// its UAV's anchor.
    fn measured_cables(
        &self,
        x: &SystemState,
    ) -> (Vector3<f64>, Matrix3<f64>, [Vector3<f64>; MAX_CABLES]) {
        let p = Vector3::from(x.payload_position);
        let [w, i, j, k] = x.payload_orientation;
        let rm = UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k))
            .to_rotation_matrix()
            .into_inner();
        let mut l = [Vector3::zeros(); MAX_CABLES];
        for (c, l) in l.iter_mut().enumerate().take(self.m) {
            let [w, i, j, k] = x.uav_orientation[c];
            let q = UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k));
            let anchor = Vector3::from(x.uav_position[c]) + q * self.anchor_offset;
            *l = anchor - (p + rm * self.formation.pb[c]);
        }
        (p, rm, l)
    }

    /// [`Self::step`], the obstacle inputs also from `measured`: a disturbance that pushes
    /// the payload or a UAV toward an obstacle makes the avoidance act, though the reference
    /// stayed clear. Per part (the payload, each cable with its UAV) the measured repulsion
    /// (Eqs. 27-28) takes over from the reference's as the measured part comes nearer the
    /// obstacle than the reference's by more than [`MEASURED_BAND_M`].
    pub fn step_measured(
        &mut self,
        cmd: &HapticCommand,
        measured: Option<&SystemState>,
        out: &mut Reference,
    ) -> Result<(), StepError> {
        let m = self.m;
        let f = &self.formation;
        // The reference configuration this cycle starts from.
        let p = self.position.position();
        let rpy = self.attitude.position();
        let r = rotation_from_rpy(&rpy);
        let n_ref: [Vector3<f64>; MAX_CABLES] = {
            let mut n = [Vector3::zeros(); MAX_CABLES];
            n[..m].copy_from_slice(self.internal.n_ref());
            n
        };
        let mut b = [Vector3::zeros(); MAX_CABLES];
        let mut n_des = [Vector3::zeros(); MAX_CABLES];
        for i in 0..m {
            b[i] = r * f.pb[i];
            n_des[i] = r * direction_from_angles(self.elevation[i].elevation(), f.azimuth[i]);
        }

        // Inputs: the operator (4.1.1) and the obstacles (Eqs. 27-28).
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let ok = finite(&cmd.velocity) && finite(&cmd.rpy_rate) && cmd.elevation_rate.is_finite();
        let p_dot_hmn = if ok {
            Vector3::from(cmd.velocity)
        } else {
            Vector3::zeros()
        };
        let rpy_rate_hmn = if ok {
            Vector3::from(cmd.rpy_rate)
        } else {
            Vector3::zeros()
        };
        let eta_rate_hmn = if ok { cmd.elevation_rate } else { 0.0 };
        let omega_hmn = world_rates_from_rpy_rates(&rpy, &rpy_rate_hmn);
        // The measured system's first, so that the avoidance's spheres and hits stay the
        // reference's (what the scene shows).
        let real = match measured {
            Some(x) => {
                let (pm, rm, mut nm) = self.measured_cables(x);
                for n in &mut nm[..m] {
                    *n = n.try_normalize(1e-9).unwrap_or_else(Vector3::zeros);
                }
                let f = &self.formation;
                // A measurement the queries refuse (a degenerate pose or cable) leaves the
                // reference's.
                self.avoidance
                    .compute(&pm, &rm, &f.pb[..m], &nm[..m], &f.rho[..m])
                    .ok()
            }
            None => None,
        };
        let f = &self.formation;
        let mut obs = self
            .avoidance
            .compute(&p, &r, &f.pb[..m], &n_ref[..m], &f.rho[..m])?;
        if let Some(real) = real {
            let (plan, meas) = (obs.clearance, real.clearance);
            let w = measured_weight(plan.payload, meas.payload);
            obs.p_dot_obs = obs.p_dot_obs.lerp(&real.p_dot_obs, w);
            for i in 0..m {
                let near = |c: &Clearance| c.cable[i].min(c.uav[i]);
                let w = measured_weight(near(&plan), near(&meas));
                obs.omega_obs[i] = obs.omega_obs[i].lerp(&real.omega_obs[i], w);
                obs.clearance.cable[i] = obs.clearance.cable[i].min(real.clearance.cable[i]);
                obs.clearance.uav[i] = obs.clearance.uav[i].min(real.clearance.uav[i]);
            }
            obs.clearance.payload = obs.clearance.payload.min(real.clearance.payload);
            obs.clearance.uav_separation = obs
                .clearance
                .uav_separation
                .min(real.clearance.uav_separation);
        }
        let f = &self.formation;
        self.clearance = obs.clearance;

        // DIB (Eqs. 31-34) on N_ref against N_des.
        let a_ref = wrench_matrix(&n_ref[..m], &b[..m])?;
        let a_des = wrench_matrix(&n_des[..m], &b[..m])?;
        let mut d = self.dib.step(&DibInput {
            p_dot_hmn,
            p_dot_obs: obs.p_dot_obs,
            omega_hmn,
            a_ref: &a_ref,
            a_des: &a_des,
        });
        // The cables' headroom: a push is blocked, like one the capability ratio blocks, while
        // the deformed formation N_ref would carry the payload through the push's acceleration
        // with less than `ratio` of the room to the tension bounds that the desired one N_des
        // has (the squeeze changes both).
        if let Some(guard) = &mut self.headroom
            && !d.trn.active
            && p_dot_hmn.norm() > 0.0
            && guard.blocks(&p_dot_hmn, &a_ref, &a_des)
        {
            d.trn.active = true;
            d.trn.velocity = obs.p_dot_obs;
        }
        // The rotation channel is shaped in roll-pitch-yaw rates: pass or block the operator's.
        let rpy_rate_dib = if d.rot.active {
            Vector3::zeros()
        } else {
            rpy_rate_hmn
        };

        // Input shaping (App. A).
        let sp = self.position.step(&d.trn.velocity);
        let sa = self.attitude.step(&rpy_rate_dib);
        let omega = world_rates_from_rpy_rates(&sa.x, &sa.v);
        let omega_dot = world_acceleration_from_rpy(&sa.x, &sa.v, &sa.a);
        let payload = PayloadMotion {
            p: sp.x,
            r: rotation_from_rpy(&sa.x),
            twist: Vector6::new(sp.v.x, sp.v.y, sp.v.z, omega.x, omega.y, omega.z),
            accel: Vector6::new(
                sp.a.x,
                sp.a.y,
                sp.a.z,
                omega_dot.x,
                omega_dot.y,
                omega_dot.z,
            ),
        };
        let mut setpoints = [ElevationSetpoint::default(); MAX_CABLES];
        for i in 0..m {
            let e = self.elevation[i].step(eta_rate_hmn);
            setpoints[i] = ElevationSetpoint {
                eta: e.eta,
                eta_dot: e.eta_dot,
                eta_ddot: e.eta_ddot,
            };
        }

        // Internal motions (Eqs. 29-30) and the anchors (Eq. 2, Prop. 1).
        let cables = self.internal.step(&crate::internal::InternalInputs {
            payload: &payload,
            elevation: &setpoints[..m],
            omega_obs: &obs.omega_obs[..m],
        })?;
        anchor_references_from(&payload, &f.pb[..m], &f.rho[..m], cables, &mut self.anchors)?;

        out.position = sp.x.into();
        out.rpy = sa.x.into();
        out.velocity = sp.v.into();
        out.angular_velocity = omega.into();
        out.acceleration = sp.a.into();
        out.angular_acceleration = omega_dot.into();
        self.anchors.write_to(out);
        cables.write_diagnostics(&mut out.diag);
        let g = &mut out.diag;
        g.human_velocity = p_dot_hmn.into();
        g.obstacle_velocity = obs.p_dot_obs.into();
        g.dib_velocity = d.trn.velocity.into();
        g.human_angular_velocity = omega_hmn.into();
        g.dib_angular_velocity = d.rot.velocity.into();
        g.dib_ratio_trn = d.trn.ratio;
        g.dib_ratio_rot = d.rot.ratio;
        g.dib_active_trn = d.trn.active as u32;
        g.dib_active_rot = d.rot.active as u32;
        Ok(())
    }
}

/// The squeeze every cable shares, from each cable's measured elevation offset (or rate) from
/// its formation's: their median. The operator's squeeze moves all cables alike; the
/// avoidance deflects the few that face an obstacle, and the median ignores them while they
/// are fewer than half. Sorts `offsets`; 0 for none, NaN if one is NaN.
pub fn common_squeeze(offsets: &mut [f64]) -> f64 {
    if offsets.iter().any(|o| o.is_nan()) {
        return f64::NAN;
    }
    offsets.sort_by(f64::total_cmp);
    match offsets.len() {
        0 => 0.0,
        n if n % 2 == 1 => offsets[n / 2],
        n => 0.5 * (offsets[n / 2 - 1] + offsets[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(v: [f64; 3]) -> HapticCommand {
        HapticCommand {
            velocity: v,
            device_ok: 1,
            ..Default::default()
        }
    }

    #[test]
    fn no_input_and_no_obstacle_gives_the_hover_reference() {
        let cfg = Config::default();
        let mut g = Generator::from_config(&cfg).unwrap();
        let hover = crate::hover::HoverReference::new(
            crate::formation::from_config(&cfg),
            Vector3::from(cfg.initial.position),
            Vector3::zeros(),
        );
        let mut a = Reference::default();
        let mut h = Reference::default();
        hover.fill(&mut h);
        for _ in 0..2000 {
            g.step(&cmd([0.0; 3]), &mut a).unwrap();
        }
        for i in 0..8 {
            for k in 0..3 {
                assert!((a.anchor[i][k] - h.anchor[i][k]).abs() < 1e-9);
            }
        }
        assert_eq!(a.diag.dib_active_trn, 0);
        assert_eq!(a.diag.dib_ratio_trn, 1.0);
    }

    #[test]
    fn a_rejoin_continues_the_measured_motion_then_brakes_within_the_bounds() {
        // The vehicles cruise at 0.8 m/s along y, 2 m from where the reference stood: the
        // rejoined reference starts there, at that velocity, and with no input brakes at the
        // shaping bound to rest.
        let cfg = Config::default();
        let mut g = Generator::from_config(&cfg).unwrap();
        let mut r = Reference::default();
        g.step(&cmd([0.0; 3]), &mut r).unwrap();
        let mut x = SystemState {
            payload_position: [r.position[0], r.position[1] + 2.0, r.position[2]],
            payload_orientation: [1.0, 0.0, 0.0, 0.0],
            payload_velocity: [0.0, 0.8, 0.0],
            ..Default::default()
        };
        for i in 0..8 {
            x.uav_position[i] = [r.anchor[i][0], r.anchor[i][1] + 2.0, r.anchor[i][2]];
            x.uav_orientation[i] = [1.0, 0.0, 0.0, 0.0];
        }
        g.rejoin(&x, None, true).unwrap();
        g.step(&cmd([0.0; 3]), &mut r).unwrap();
        assert!((r.position[1] - x.payload_position[1]).abs() < 1e-9);
        assert!((r.velocity[1] - 0.8).abs() < 1e-3, "{:?}", r.velocity);
        let mut last = r.velocity[1];
        for _ in 0..4000 {
            g.step(&cmd([0.0; 3]), &mut r).unwrap();
            let dv = last - r.velocity[1];
            assert!(dv >= -1e-12 && dv <= cfg.limits.acceleration_max * 1e-3 + 1e-9);
            last = r.velocity[1];
        }
        assert!(last.abs() < 1e-3, "still moving at {last} m/s");
        // Braking from 0.8 m/s at 0.5 m/s^2 takes at least 0.64 m.
        let travelled = r.position[1] - x.payload_position[1];
        assert!(travelled > 0.64 && travelled < 1.5, "{travelled} m");
    }

    /// The measured state of a formation at `p`, every cable at its formation elevation plus
    /// `offset[i]` (rad).
    fn formation_at(g: &Generator, p: Vector3<f64>, offset: &[f64]) -> SystemState {
        formation_turned(g, p, offset, &[0.0; MAX_CABLES])
    }

    /// The formation at `p` with elevation and azimuth offsets per cable (rad).
    fn formation_turned(
        g: &Generator,
        p: Vector3<f64>,
        offset: &[f64],
        turn: &[f64],
    ) -> SystemState {
        let mut x = SystemState {
            payload_position: p.into(),
            payload_orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let f = &g.formation;
        for i in 0..g.m {
            let n = direction_from_angles(f.elevation[i] + offset[i], f.azimuth[i] + turn[i]);
            let anchor = p + f.pb[i] + n * f.rho[i];
            x.uav_position[i] = (anchor - g.anchor_offset).into();
            x.uav_orientation[i] = [1.0, 0.0, 0.0, 0.0];
        }
        x
    }

    #[test]
    fn a_restart_takes_the_shared_squeeze_and_not_the_avoidance_deflection() {
        // Squeezed by 10 deg, and two cables facing a wall deflected 8 deg further: the
        // restarted generator's desired elevations are the formation's plus 10 deg, so the
        // avoidance (which put the 8 deg into N_ref) does not deflect them twice.
        let cfg = Config::default();
        let mut g = Generator::from_config(&cfg).unwrap();
        let sq = 10f64.to_radians();
        let mut off = [sq; 8];
        off[2] += 8f64.to_radians();
        off[3] += 8f64.to_radians();
        let x = formation_at(&g, Vector3::new(0.0, 0.0, 3.0), &off);
        g.rejoin(&x, None, true).unwrap();
        for i in 0..8 {
            let want = g.formation.elevation[i] + sq;
            let got = g.elevation[i].elevation();
            assert!(
                (got - want).abs() < 1e-9,
                "cable {i}: {got} rad, want {want}"
            );
        }
        // N_ref is where the cables are, deflection included.
        let (eta2, _) = angles_from_direction(&g.internal.n_ref()[2]);
        assert!((eta2 - (g.formation.elevation[2] + off[2])).abs() < 1e-9);
        assert_eq!(common_squeeze(&mut [3.0, 1.0, 2.0, 100.0]), 2.5);
        assert_eq!(common_squeeze(&mut []), 0.0);
        assert!(common_squeeze(&mut [1.0, f64::NAN]).is_nan());
    }

    #[test]
    fn a_rejoin_after_a_hold_keeps_the_operators_squeeze() {
        // Our state is intact after a plant hold: the squeeze the operator shaped stays, the
        // measured (deflected) elevations only re-seat N_ref.
        let cfg = Config::default();
        let mut g = Generator::from_config(&cfg).unwrap();
        let mut r = Reference::default();
        let shrink = HapticCommand {
            elevation_rate: 0.2,
            ..cmd([0.0; 3])
        };
        for _ in 0..3000 {
            g.step(&shrink, &mut r).unwrap();
        }
        let before: Vec<f64> = (0..8).map(|i| g.elevation[i].elevation()).collect();
        assert!(
            before[0] > g.formation.elevation[0] + 0.05,
            "no squeeze: {before:?}"
        );
        let x = formation_at(&g, Vector3::from(r.position), &[0.3; 8]);
        g.rejoin(&x, None, false).unwrap();
        for (i, b) in before.iter().enumerate() {
            assert_eq!(g.elevation[i].elevation(), *b, "cable {i}");
        }
    }

    /// The squeeze offsets every elevation alike and stops for all once one cable reaches a
    /// limit: the default formation's 38/42 deg split, squeezed for longer than it takes,
    /// ends at 66/70 and opened again at 25/29; clamped cable by cable it went 70/70 and
    /// came back down together.
    #[test]
    fn a_squeeze_keeps_the_formation_s_shape_at_the_limits() {
        let cfg = Config::default();
        let mut g = Generator::from_config(&cfg).unwrap();
        let mut r = Reference::default();
        let press = |rate: f64| HapticCommand {
            elevation_rate: rate,
            ..cmd([0.0; 3])
        };
        let deg = |g: &Generator| -> Vec<f64> {
            (0..8)
                .map(|i| g.elevation[i].elevation().to_degrees())
                .collect()
        };
        assert_eq!(
            deg(&g)[..2].iter().map(|e| e.round()).collect::<Vec<_>>(),
            [38.0, 42.0]
        );
        // 0.1 rad/s for 8 s: 46 deg asked, 28 deg of room.
        for _ in 0..8000 {
            g.step(&press(0.1), &mut r).unwrap();
        }
        for (i, e) in deg(&g).iter().enumerate() {
            let want = if i % 2 == 0 { 66.0 } else { 70.0 };
            assert!((e - want).abs() < 1e-6, "cable {i} at {e} deg");
        }
        for _ in 0..12_000 {
            g.step(&press(-0.1), &mut r).unwrap();
        }
        for (i, e) in deg(&g).iter().enumerate() {
            let want = if i % 2 == 0 { 25.0 } else { 29.0 };
            assert!((e - want).abs() < 1e-6, "cable {i} at {e} deg");
        }
    }

    /// The DIB sees the cables' headroom: with three cables of the default formation swung
    /// 30 deg toward the +x side (the avoidance turning them from something there), holding
    /// the payload leaves less than half the room to the tension bounds that the desired
    /// formation leaves, and a push is blocked; without the guard (ratio 0) the closed-form
    /// DIB lets it pass.
    #[test]
    fn a_push_is_blocked_while_the_deformed_cables_near_their_tension_bounds() {
        let mut turn = [0.0; MAX_CABLES];
        turn[1] = -30f64.to_radians();
        turn[2] = -30f64.to_radians();
        turn[3] = -30f64.to_radians();
        let run = |ratio: f64| {
            let mut cfg = Config::default();
            cfg.generator.tension_headroom_ratio = ratio;
            let mut g = Generator::from_config(&cfg).unwrap();
            let x = formation_turned(&g, Vector3::new(0.0, 0.0, 4.0), &[0.0; 8], &turn);
            g.rejoin(&x, None, false).unwrap();
            // The premise: the room to the bounds in N_ref against N_des.
            let room = |n: &[Vector3<f64>]| {
                let b: Vec<Vector3<f64>> = g.formation.pb[..8].to_vec();
                let a = wrench_matrix(n, &b).unwrap();
                let mut t = TensionDistributor::new(TensionParams::uniform(8, 0.1, 10.0)).unwrap();
                let hold = acts_model::gravity_wrench(cfg.system.payload.mass);
                let o = t.solve(&a, &hold);
                (0..8)
                    .map(|i| (o.tensions[i] - 0.1).min(10.0 - o.tensions[i]))
                    .fold(f64::INFINITY, f64::min)
            };
            let n_des: Vec<Vector3<f64>> = (0..8)
                .map(|i| direction_from_angles(g.formation.elevation[i], g.formation.azimuth[i]))
                .collect();
            let n_ref: Vec<Vector3<f64>> = g.internal.n_ref()[..8].to_vec();
            let (r_ref, r_des) = (room(&n_ref), room(&n_des));
            let mut r = Reference::default();
            g.step(&cmd([0.3, 0.0, 0.0]), &mut r).unwrap();
            (r.diag.dib_active_trn, r_ref / r_des)
        };
        let (_, share) = run(0.0);
        assert!(
            share < 0.5,
            "the deformed formation keeps {share} of the room"
        );
        assert_eq!(run(0.0).0, 0, "the closed form alone passes the push");
        assert_eq!(run(0.5).0, 1, "the headroom guard blocks it");
    }

    /// The guard weighs the push's acceleration. A light payload (1 kg), three cables on the
    /// +y side lifted 10 deg and turned 10 deg (the avoidance taking them over and around
    /// something): holding the payload they keep more than half the desired formation's
    /// room, and the closed-form DIB passes both pushes below. One toward the lifted cables
    /// (+x+y) needs their pull for its acceleration and would leave them less than half the
    /// room: the guard blocks it, and passes the opposite one (-x-y), which they need not
    /// carry.
    #[test]
    fn a_push_is_blocked_when_its_acceleration_would_take_the_cables_room() {
        let (mut lift, mut turn) = ([0.0; 8], [0.0; 8]);
        for i in 1..=3 {
            lift[i] = 10f64.to_radians();
            turn[i] = -10f64.to_radians();
        }
        let run = |ratio: f64, push: [f64; 3]| {
            let mut cfg = Config::default();
            cfg.system.payload.mass = 1.0;
            cfg.generator.tension_headroom_ratio = ratio;
            let mut g = Generator::from_config(&cfg).unwrap();
            let x = formation_turned(&g, Vector3::new(0.0, 0.0, 4.0), &lift, &turn);
            g.rejoin(&x, None, false).unwrap();
            // The premise: at rest N_ref keeps more than half of N_des's room.
            let b: Vec<Vector3<f64>> = g.formation.pb[..8].to_vec();
            let n_des: Vec<Vector3<f64>> = (0..8)
                .map(|i| direction_from_angles(g.formation.elevation[i], g.formation.azimuth[i]))
                .collect();
            let a_des = wrench_matrix(&n_des, &b).unwrap();
            let a_ref = wrench_matrix(&g.internal.n_ref()[..8], &b).unwrap();
            let mut guard =
                HeadroomGuard::new(8, &cfg.limits, cfg.system.payload.mass, ratio).unwrap();
            let hold = acts_model::gravity_wrench(cfg.system.payload.mass);
            let at_rest = guard.room(&a_ref, &hold) / guard.room(&a_des, &hold);
            assert!(
                at_rest > 0.5,
                "at rest N_ref keeps only {at_rest} of the room"
            );
            let mut r = Reference::default();
            g.step(&cmd(push), &mut r).unwrap();
            r.diag.dib_active_trn
        };
        let toward = [0.2, 0.2, 0.0];
        let away = [-0.2, -0.2, 0.0];
        assert_eq!(
            run(0.0, toward),
            0,
            "the closed form alone passes the push toward"
        );
        assert_eq!(
            run(0.0, away),
            0,
            "the closed form alone passes the push away"
        );
        assert_eq!(run(0.5, away), 0, "the guard passes the push away");
        assert_eq!(run(0.5, toward), 1, "the guard blocks the push toward");
    }

    #[test]
    fn a_push_moves_the_reference_within_the_shaping_bounds() {
        let cfg = Config::default();
        let mut g = Generator::from_config(&cfg).unwrap();
        let mut r = Reference::default();
        for _ in 0..5000 {
            g.step(&cmd([0.5, 0.0, 0.0]), &mut r).unwrap();
            let v = Vector3::from(r.velocity).norm();
            assert!(v <= cfg.limits.velocity_max + 1e-12);
        }
        // 5 s at up to 0.5 m/s after a shaped start: moved, not more than 2.5 m.
        assert!(
            r.position[0] > 1.5 && r.position[0] < 2.5,
            "{:?}",
            r.position
        );
        // Loop closure of Eq. 1 for every anchor.
        let rm = rotation_from_rpy(&Vector3::from(r.rpy));
        let f = crate::formation::from_config(&cfg);
        for i in 0..8 {
            let l = Vector3::from(r.anchor[i]) - Vector3::from(r.position) - rm * f.pb[i];
            assert!((l.norm() - f.rho[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn a_push_toward_a_wall_makes_the_avoidance_act_though_the_reference_is_clear() {
        let mut cfg = Config::default();
        // Wall face at x = 3.2 m: the UAVs (formation radius ~1.9 m) are 1.3 m from it, beyond
        // the potential's range (delta_max = 1 m); nothing repels the reference.
        cfg.obstacles.push(acts_config::Obstacle::Cuboid {
            center: [4.2, 0.0, 3.0],
            half_extents: [1.0, 6.0, 4.0],
            yaw_deg: 0.0,
        });
        let mut g = Generator::from_config(&cfg).unwrap();
        let mut r = Reference::default();
        g.step(&cmd([0.0; 3]), &mut r).unwrap();
        assert_eq!(Vector3::from(r.diag.obstacle_velocity), Vector3::zeros());
        let start = Vector3::from(r.position);
        // Tracking the reference (within mm): the measured system adds nothing.
        let on_track = formation_at(&g, start, &[0.0; 8]);
        g.step_measured(&cmd([0.0; 3]), Some(&on_track), &mut r)
            .unwrap();
        assert_eq!(Vector3::from(r.diag.obstacle_velocity), Vector3::zeros());
        // Pushed 0.6 m toward the wall (the formation moved with it): the UAVs facing it come
        // within 0.7 m, and the measured cables' repulsion (Eq. 28) turns the reference's away
        // from the wall (-x), as it would turn a reference that came that near.
        let reach = |r: &Reference| r.anchor[0][0] - r.position[0];
        let reach0 = reach(&r);
        let pushed = formation_at(&g, start + Vector3::new(0.6, 0.0, 0.0), &[0.0; 8]);
        for _ in 0..2000 {
            g.step_measured(&cmd([0.0; 3]), Some(&pushed), &mut r)
                .unwrap();
        }
        assert!(g.clearance.min() < 0.75, "clearance {:?}", g.clearance);
        let turned = reach0 - reach(&r);
        assert!(
            turned > 0.01,
            "cable 0 turned {turned} m away from the wall"
        );
        // Without the measurement the reference does not move at all.
        let mut g0 = Generator::from_config(&cfg).unwrap();
        let mut r0 = Reference::default();
        for _ in 0..2000 {
            g0.step(&cmd([0.0; 3]), &mut r0).unwrap();
        }
        assert!((reach(&r0) - reach0).abs() < 1e-9);
    }

    #[test]
    fn a_wall_ahead_stops_the_push() {
        let mut cfg = Config::default();
        // Wall face at x = 3.5 m, the UAVs reach it first (formation radius ~1.9 m).
        cfg.obstacles.push(acts_config::Obstacle::Cuboid {
            center: [4.5, 0.0, 3.0],
            half_extents: [1.0, 6.0, 4.0],
            yaw_deg: 0.0,
        });
        let mut g = Generator::from_config(&cfg).unwrap();
        let mut r = Reference::default();
        let mut blocked = false;
        for _ in 0..30_000 {
            g.step(&cmd([0.3, 0.0, 0.0]), &mut r).unwrap();
            blocked |= r.diag.dib_active_trn != 0;
        }
        assert!(
            g.clearance.cables_and_uavs() >= cfg.generator.delta_min,
            "{:?}",
            g.clearance
        );
        assert!(
            r.position[0] < 3.5 - 0.3,
            "payload ran into the wall: {:?}",
            r.position
        );
        assert!(
            blocked || Vector3::from(r.diag.obstacle_velocity).norm() > 0.0,
            "neither the DIB nor the obstacle input acted"
        );
    }
}
