//! On-board hold: what each vehicle's own autopilot does when offboard commands stop, as a
//! PX4-style offboard-loss failsafe would (hold position). The plant applies it once actuation
//! has been stale for `plant.hold_ms`; it is the vehicles' behaviour, not the controller's.
//!
//! Each UAV brakes to a stop and holds there, with its own yaw, on its own state, as a PX4
//! position hold brakes from the speed it had (stopping dead would jerk the payload the
//! fleet drags, slacken cables and snap them):
//! - set-point: from the position p0 and velocity v0 it had when the hold began, it brakes
//!   along v0 with a deceleration that rises smoothly to `plant.hold_deceleration` (a) and
//!   falls back to zero (`acts_model::braking`: a half-cosine speed profile, so neither the
//!   hold nor the controller taking over mid-brake meets a step in acceleration); it stops
//!   after pi |v0| / (2 a) s at p0 + pi |v0|^2 / (4 a) v0/|v0|, then holds that point;
//! - outer loop (world frame): F = m_i (kp e + ki int(e) + kd (v_ref - v) + a_ref) +
//!   m_i g e3 + t_i n_i, with e = p_ref - p and the cable's pull `t_i n_i` frozen at the
//!   moment the hold begins: what an autopilot's integrator had converged to. (Feeding back
//!   the live tension would close an algebraic loop through the rope constraint, and the
//!   fleet would climb.)
//! - thrust tau_i = |F| (clamped by the plant), along the body z axis the inner loop turns to F;
//! - inner loop (body frame): geometric attitude PD toward the R_des whose z axis is F / |F|,
//!   zeta = -k_R e_R - k_w omega + omega x J omega, e_R = vee(R_des^T R - R^T R_des) / 2.
//!
//! Gains are fixed properties of the simulated autopilot: a 4 rad/s position loop (kp = 16,
//! kd = 8, ki = 16: s^3 + 8 s^2 + 16 s + 16 is stable) whose integral takes up what the frozen
//! pull misses, and a 20 rad/s attitude loop (damping 0.7) scaled by the true inertia, five
//! times faster.

use crate::{Actuation, PlantParams, PlantState};
use acts_model::braking::brake_along;
use acts_shm_types::MAX_UAVS;
use nalgebra::{Matrix3, Vector3};

/// Position loop natural frequency (rad/s); critically damped.
const POSITION_RAD_S: f64 = 4.0;
/// Integral gain of the position loop (1/s^3).
const POSITION_KI: f64 = 16.0;
/// Attitude loop natural frequency (rad/s) and damping ratio.
const ATTITUDE_RAD_S: f64 = 20.0;
const ATTITUDE_DAMPING: f64 = 0.7;

/// The hold set-points, taken when the hold begins.
#[derive(Debug, Clone, Copy)]
pub struct OnboardHold {
    position: [Vector3<f64>; MAX_UAVS],
    velocity: [Vector3<f64>; MAX_UAVS],
    /// Braking deceleration (m/s^2, > 0).
    deceleration: f64,
    /// Time since the hold began (s).
    t: f64,
    yaw: [f64; MAX_UAVS],
    /// The cable's pull on each UAV when the hold began (N, world).
    pull: [Vector3<f64>; MAX_UAVS],
    /// Integral of the position error (m s).
    integral: [Vector3<f64>; MAX_UAVS],
    m: usize,
}

fn vee(s: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
}

impl OnboardHold {
    /// Brakes every UAV from where `s` has it and how it moves, at `deceleration` m/s^2 (the
    /// config's `plant.hold_deceleration`, validated > 0).
    pub fn engage(s: &PlantState, deceleration: f64) -> Self {
        let mut position = [Vector3::zeros(); MAX_UAVS];
        let mut velocity = [Vector3::zeros(); MAX_UAVS];
        let mut yaw = [0.0; MAX_UAVS];
        let mut pull = [Vector3::zeros(); MAX_UAVS];
        for i in 0..s.m {
            let u = &s.uav[i];
            position[i] = u.position;
            velocity[i] = u.velocity;
            yaw[i] = u.orientation.euler_angles().2;
            let n = (u.anchor - s.cable[i].attachment)
                .try_normalize(1e-9)
                .unwrap_or_else(Vector3::z);
            pull[i] = n * s.cable[i].tension;
        }
        Self {
            position,
            velocity,
            deceleration,
            t: 0.0,
            yaw,
            pull,
            integral: [Vector3::zeros(); MAX_UAVS],
            m: s.m,
        }
    }

    /// The autopilots' commands for state `s`, for one step of `p.solver.dt`.
    pub fn command(&mut self, p: &PlantParams, s: &PlantState, out: &mut Actuation) {
        let mass = p.uav.mass;
        let kp = POSITION_RAD_S * POSITION_RAD_S;
        let kd = 2.0 * POSITION_RAD_S;
        let j = p.uav.inertia;
        let k_r = j * ATTITUDE_RAD_S * ATTITUDE_RAD_S;
        let k_w = j * 2.0 * ATTITUDE_DAMPING * ATTITUDE_RAD_S;
        for i in 0..self.m {
            let u = &s.uav[i];
            let (p_ref, v_ref, a_ref) = brake_along(
                &self.position[i],
                &self.velocity[i],
                self.deceleration,
                self.t,
            );
            let e = p_ref - u.position;
            self.integral[i] += e * p.solver.dt;
            let f = mass
                * (kp * e + POSITION_KI * self.integral[i] + kd * (v_ref - u.velocity) + a_ref)
                + Vector3::z() * mass * crate::G
                + self.pull[i];
            let r = u.rotation;
            let thrust = f.norm();
            let b3 = f.try_normalize(1e-9).unwrap_or_else(Vector3::z);
            let heading = Vector3::new(self.yaw[i].cos(), self.yaw[i].sin(), 0.0);
            let b2 = b3
                .cross(&heading)
                .try_normalize(1e-9)
                .unwrap_or_else(Vector3::y);
            let b1 = b2.cross(&b3);
            let r_des = Matrix3::from_columns(&[b1, b2, b3]);
            let e_r = 0.5 * vee(&(r_des.transpose() * r - r.transpose() * r_des));
            let w = u.angular_velocity;
            let torque =
                -k_r.component_mul(&e_r) - k_w.component_mul(&w) + w.cross(&j.component_mul(&w));
            out.uav[i].thrust = thrust;
            out.uav[i].torque = torque;
        }
        self.t += p.solver.dt;
    }

    /// Where UAV `i`'s braking ends.
    pub fn stopping_point(&self, i: usize) -> Vector3<f64> {
        brake_along(
            &self.position[i],
            &self.velocity[i],
            self.deceleration,
            f64::INFINITY,
        )
        .0
    }
}
