//! One controller cycle (section 4.3): task-space inverse dynamics (Eq. 35) -> tension
//! distribution (Eqs. 38-42) -> per-UAV outer/inner loops (4.3.2).
//!
//! Inputs are the MEASURED state (what the sensors report) and the generator's reference.
//! The cable anchor is not at the UAV's centre of mass (Fig. 9a): Assumption 1 fails. The
//! anchor's offset in the body frame is a known geometric constant, so the controller locates
//! each anchor as `a_i = c_i + R_Qi P_offset` from the measured centre of mass `c_i`, computes
//! the cable directions from it and steers the anchor (not the centre of mass) onto chi_ref.
//! Without this the UAVs would hold their centres of mass on chi_ref and the payload would hang
//! one offset (5 cm) low. The cable also pulls the UAV at the anchor, a torque
//! `P_offset x (R_Qi^T (-t_i n_i))` about its centre of mass; left to the PD attitude loop it
//! becomes a ~1 deg steady tilt error and ~2 cm of position error, so it is fed forward with
//! the requested tension. `controller.anchor = "com"` runs the controller as the paper states
//! it under Assumption 1 instead: the anchor at the centre of mass, no cable torque.

use crate::quadrotor::{AnchorReference, QuadrotorController, QuadrotorParams, QuadrotorState};
use crate::task_space::{PayloadState, TaskSpaceController, TaskSpaceGains};
use crate::tension::{TensionDistributor, TensionParamError, TensionParams};
use acts_config::Config;
use acts_model::{
    MAX_CABLES, ParamError, PayloadInertia, PayloadMotion, rotation_from_rpy, wrench_matrix,
};
use acts_shm_types::{Actuation, Reference, SystemState};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3, Vector6};

#[derive(Debug, Clone)]
pub struct ClosedLoop {
    m: usize,
    pb: [Vector3<f64>; MAX_CABLES],
    task: TaskSpaceController,
    tension: TensionDistributor,
    quad: QuadrotorController,
    anchor_offset: Vector3<f64>,
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn rot(q: &[f64; 4]) -> Matrix3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
        .to_rotation_matrix()
        .into_inner()
}

/// Why a cycle could not produce a fresh actuation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    /// The measured state or the reference holds a NaN or infinity.
    #[error("non-finite input `{0}`")]
    NonFinite(&'static str),
    /// A cable has (numerically) zero length: UAV on top of its attachment point.
    #[error("cable {0} has zero length")]
    DegenerateCable(usize),
    /// The reference's UAV count differs from ours.
    #[error("reference UAV count differs from the config")]
    CountMismatch,
}

/// Why a controller could not be built from a config; names the config section.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// A parameter of one part (`system.payload`, `controller.payload gains`, `controller.uav`).
    #[error("{section}: {source}")]
    Param {
        /// The config section.
        section: &'static str,
        /// The parameter.
        source: ParamError,
    },
    /// The tension limits or `controller.alpha`.
    #[error("tension distribution: {0}")]
    Tension(#[from] TensionParamError),
}

fn param(section: &'static str) -> impl Fn(ParamError) -> ControllerError {
    move |source| ControllerError::Param { section, source }
}

impl ClosedLoop {
    pub fn from_config(cfg: &Config) -> Result<Self, ControllerError> {
        let m = cfg.uavs();
        let s = &cfg.system;
        let payload = PayloadInertia::solid_box(s.payload.mass, Vector3::from(s.payload.size))
            .map_err(param("system.payload"))?;
        let c = &cfg.controller;
        let gains = TaskSpaceGains {
            k1: Vector6::from(c.payload_kd),
            k2: Vector6::from(c.payload_kp),
        };
        let task =
            TaskSpaceController::new(payload, gains).map_err(param("controller.payload gains"))?;
        let mut tp = TensionParams::uniform(m, cfg.limits.tension_min, cfg.limits.tension_max)
            .with_alpha(c.alpha)
            .with_margin(c.tension_margin);
        tp.m = m;
        let tension = TensionDistributor::new(tp)?;
        let mut qp = QuadrotorParams {
            mass: s.uav.mass,
            inertia: Matrix3::from_diagonal(&Vector3::from(s.uav.controller_inertia)),
            tau_max: s.uav.thrust_max,
            max_tilt: c.max_tilt_deg.to_radians(),
            ..Default::default()
        };
        qp.gains.k1 = Vector3::repeat(c.uav_kd);
        qp.gains.k2 = Vector3::repeat(c.uav_kp);
        qp.gains.kp = Vector3::from(c.attitude_kp);
        qp.gains.kd = Vector3::from(c.attitude_kd);
        let quad = QuadrotorController::new(qp).map_err(param("controller.uav"))?;
        let mut pb = [Vector3::zeros(); MAX_CABLES];
        for (i, a) in s.formation.attachments.iter().enumerate().take(MAX_CABLES) {
            pb[i] = v3(a);
        }
        Ok(Self {
            m,
            pb,
            task,
            tension,
            quad,
            anchor_offset: match c.anchor {
                acts_config::AnchorModel::Offset => Vector3::from(s.uav.anchor_offset),
                acts_config::AnchorModel::CentreOfMass => Vector3::zeros(),
            },
        })
    }

    pub fn infeasible_count(&self) -> u64 {
        self.tension.infeasible_count()
    }

    /// One cycle: writes thrust, torque, requested tensions and wrench into `out`.
    pub fn step(
        &mut self,
        r: &Reference,
        x: &SystemState,
        out: &mut Actuation,
    ) -> Result<(), StepError> {
        let m = self.m;
        if r.count as usize != m {
            return Err(StepError::CountMismatch);
        }
        let p = v3(&x.payload_position);
        let rm = rot(&x.payload_orientation);
        let twist = Vector6::new(
            x.payload_velocity[0],
            x.payload_velocity[1],
            x.payload_velocity[2],
            x.payload_angular_velocity[0],
            x.payload_angular_velocity[1],
            x.payload_angular_velocity[2],
        );
        if !(p
            .iter()
            .chain(rm.iter())
            .chain(twist.iter())
            .all(|v| v.is_finite()))
        {
            return Err(StepError::NonFinite("payload state"));
        }
        let reference = PayloadMotion {
            p: v3(&r.position),
            r: rotation_from_rpy(&v3(&r.rpy)),
            twist: Vector6::new(
                r.velocity[0],
                r.velocity[1],
                r.velocity[2],
                r.angular_velocity[0],
                r.angular_velocity[1],
                r.angular_velocity[2],
            ),
            accel: Vector6::new(
                r.acceleration[0],
                r.acceleration[1],
                r.acceleration[2],
                r.angular_acceleration[0],
                r.angular_acceleration[1],
                r.angular_acceleration[2],
            ),
        };
        // Eq. 35.
        let f_r = self
            .task
            .update(&reference, &PayloadState { p, r: rm, twist })
            .map_err(|_| StepError::NonFinite("reference or payload state"))?
            .f_r;
        // Cable directions from the measured loop closure (Eq. 1, Assumption 1).
        let mut n = [Vector3::zeros(); MAX_CABLES];
        let mut b = [Vector3::zeros(); MAX_CABLES];
        let mut anchor = [Vector3::zeros(); MAX_CABLES];
        let mut r_uav = [Matrix3::identity(); MAX_CABLES];
        for i in 0..m {
            r_uav[i] = rot(&x.uav_orientation[i]);
            anchor[i] = v3(&x.uav_position[i]) + r_uav[i] * self.anchor_offset;
            b[i] = rm * self.pb[i];
            let l = anchor[i] - p - b[i];
            let len = l.norm();
            if !len.is_finite() {
                return Err(StepError::NonFinite("uav position"));
            }
            if len < 1e-6 {
                return Err(StepError::DegenerateCable(i));
            }
            n[i] = l / len;
        }
        let a = wrench_matrix(&n[..m], &b[..m]).map_err(|_| StepError::DegenerateCable(0))?;
        // Eqs. 38-42 (keeps the last valid tensions when infeasible).
        let t = self.tension.solve(&a, &f_r);
        for i in 0..m {
            let reference = AnchorReference {
                a: v3(&r.anchor[i]),
                a_dot: v3(&r.anchor_velocity[i]),
                a_ddot: v3(&r.anchor_acceleration[i]),
            };
            let state = QuadrotorState {
                a: anchor[i],
                a_dot: v3(&x.uav_velocity[i]),
                r: r_uav[i],
                omega: v3(&x.uav_angular_velocity[i]),
            };
            let cmd = self
                .quad
                .update(&reference, &state, &n[i], t.tensions[i])
                .map_err(|e| match e {
                    crate::quadrotor::QuadrotorError::NonFinite(w) => StepError::NonFinite(w),
                })?;
            let cable_torque = self
                .anchor_offset
                .cross(&(r_uav[i].transpose() * (-n[i] * t.tensions[i])));
            out.thrust[i] = cmd.thrust;
            out.torque[i] = (cmd.torque - cable_torque).into();
            out.tension_ref[i] = t.tensions[i];
        }
        out.count = m as u32;
        out.tension_feasible = t.feasible as u32;
        out.wrench_ref = f_r.into();
        out.infeasible_count = t.infeasible_count;
        Ok(())
    }

    /// The safe state without a usable input: every UAV hovers level carrying its share of
    /// the payload's weight (no attitude torque beyond damping is possible without a state).
    pub fn safe_state(&self, cfg: &Config, out: &mut Actuation) {
        let m = self.m;
        let w = cfg.system.uav.mass * acts_model::GRAVITY
            + cfg.system.payload.mass * acts_model::GRAVITY / m as f64;
        out.count = m as u32;
        for i in 0..m {
            out.thrust[i] = w.min(cfg.system.uav.thrust_max);
            out.torque[i] = [0.0; 3];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_config::Formation;
    use acts_model::GRAVITY;

    /// Smallest tension the distribution gives at the nominal pose of `f` when the cables must
    /// hold the payload's weight and cancel a horizontal force of `push` N (any of +-x, +-y).
    fn min_tension_against_push(f: &Formation, push: f64) -> f64 {
        let m = f.count();
        let mut n = Vec::new();
        let mut b = Vec::new();
        for i in 0..m {
            let (el, az) = (f.elevation_of(i), f.azimuth_of(i));
            n.push(Vector3::new(
                el.cos() * az.cos(),
                el.cos() * az.sin(),
                el.sin(),
            ));
            b.push(v3(&f.attachments[i]));
        }
        let a = wrench_matrix(&n, &b).unwrap();
        let mut dist = TensionDistributor::new(TensionParams::uniform(m, 0.1, 10.0)).unwrap();
        let mut lowest = f64::INFINITY;
        for (fx, fy) in [(push, 0.0), (-push, 0.0), (0.0, push), (0.0, -push)] {
            let w = Vector6::new(-fx, -fy, 1.5 * GRAVITY, 0.0, 0.0, 0.0);
            let out = dist.solve(&a, &w);
            assert!(out.feasible, "push ({fx}, {fy}) infeasible");
            lowest = lowest.min(out.tensions.rows(0, m).min());
        }
        lowest
    }

    #[test]
    fn default_formation_holds_the_d2_push_off_the_tension_bound() {
        // D2 pushes the payload with 5 N; in steady state the cables cancel it. A cable left at
        // the 0.1 N bound goes slack at the first centimetre of UAV lag, so the default layout
        // must keep every cable well above it.
        let f = Formation::default();
        let t = min_tension_against_push(&f, 5.0);
        assert!(t > 0.5, "lowest tension {t} N");
        // The layout it replaced (attachments 20 deg off azimuth, all at 40 deg) sits on it.
        let mut old = f.clone();
        for (i, a) in old.attachments.iter_mut().enumerate() {
            let th = (45.0 * i as f64 + if i % 2 == 0 { 20.0 } else { -20.0 }).to_radians();
            *a = [0.28 * th.cos(), 0.28 * th.sin(), 0.1];
        }
        old.elevation_deg = vec![40.0];
        let t_old = min_tension_against_push(&old, 5.0);
        assert!(t_old < 0.1 + 1e-6, "old layout lowest tension {t_old} N");
    }
}
