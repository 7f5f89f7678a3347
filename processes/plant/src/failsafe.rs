//! On-board hold: what each vehicle's own autopilot does when offboard commands stop, as a
//! PX4-style offboard-loss failsafe would (hold position). The plant applies it once actuation
//! has been stale for `plant.hold_ms`; it is the vehicles' behaviour, not the controller's.
//!
//! Each UAV holds the position it had when the hold began, with its own yaw, on its own state:
//! - outer loop (world frame): F = m_i (kp e + ki int(e) - kd v) + m_i g e3 + t_i n_i, with
//!   e = p_hold - p and the
//!   cable's pull `t_i n_i` frozen at the moment the hold begins: what an autopilot's
//!   integrator had converged to. (Feeding back the live tension would close an algebraic loop
//!   through the rope constraint, and the fleet would climb.)
//! - thrust tau_i = |F| (clamped by the plant), along the body z axis the inner loop turns to F;
//! - inner loop (body frame): geometric attitude PD toward the R_des whose z axis is F / |F|,
//!   zeta = -k_R e_R - k_w omega + omega x J omega, e_R = vee(R_des^T R - R^T R_des) / 2.
//!
//! Gains are fixed properties of the simulated autopilot: a 4 rad/s position loop (kp = 16,
//! kd = 8, ki = 16: s^3 + 8 s^2 + 16 s + 16 is stable) whose integral takes up what the frozen
//! pull misses, and a 20 rad/s attitude loop (damping 0.7) scaled by the true inertia, five
//! times faster.

use crate::{Actuation, PlantParams, PlantState};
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
    /// Holds every UAV where `s` has it.
    pub fn engage(s: &PlantState) -> Self {
        let mut position = [Vector3::zeros(); MAX_UAVS];
        let mut yaw = [0.0; MAX_UAVS];
        let mut pull = [Vector3::zeros(); MAX_UAVS];
        for i in 0..s.m {
            let u = &s.uav[i];
            position[i] = u.position;
            yaw[i] = u.orientation.euler_angles().2;
            let n = (u.anchor - s.cable[i].attachment)
                .try_normalize(1e-9)
                .unwrap_or_else(Vector3::z);
            pull[i] = n * s.cable[i].tension;
        }
        Self {
            position,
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
            let e = self.position[i] - u.position;
            self.integral[i] += e * p.solver.dt;
            let f = mass * (kp * e + POSITION_KI * self.integral[i] - kd * u.velocity)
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
    }
}
