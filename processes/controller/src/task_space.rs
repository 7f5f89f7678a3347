//! Task-space controller of 4.3.1: closed-loop inverse dynamics of the payload (Eq. 35),
//!
//! ```text
//! f_r    = B_P z_ddot + C_P x_dot - g_P
//! z_ddot = x_ddot_ref + K1 (x_dot_ref - x_dot) + K2 e,   e = [p_ref - p; log(R_ref R^T)]
//! ```
//!
//! World frame, SI units; twist `x_dot = [p_dot; omega]` with omega in the world frame, wrench
//! `f_r = [force; moment about the origin of F_P]` (N, N m), the wrench the cables must apply
//! (Eq. 36). `B_P, C_P, g_P` are the payload model of Eqs. 16-20 (`acts_model::PayloadInertia`).
//!
//! Orientation error: the paper subtracts roll-pitch-yaw angles, which is not a vector error
//! and is inconsistent with a world-frame omega. We use the rotation vector of
//! `R_e = R_ref R^T` (the rotation that takes the current attitude to the reference, expressed
//! in the world frame). For small errors `R_e ~ I + [e]x` and `e_dot ~ omega_ref - omega`, so
//! the K1 term acts on the derivative of the K2 term and each axis is a critically damped
//! second-order system; for a single-axis error it is exact for any angle up to pi.

use acts_model::{ParamError, PayloadInertia, PayloadMotion, rotation_log};
use nalgebra::{Matrix3, Vector3, Vector6};
use std::fmt;

/// Diagonal gains of Eq. 35, order `[x, y, z, roll, pitch, yaw]` (world axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSpaceGains {
    /// Velocity gains `K1` (1/s).
    pub k1: Vector6<f64>,
    /// Pose gains `K2` (1/s^2).
    pub k2: Vector6<f64>,
}

impl Default for TaskSpaceGains {
    /// `K2 = [4, 4, 4, 6, 6, 6]`: natural frequencies 2 rad/s (translation) and 2.45 rad/s
    /// (rotation), slower than the UAV position loop (3.5 rad/s, see
    /// [`crate::quadrotor::QuadrotorGains`]) that realises the cable forces. `K1 = 2 sqrt(K2)`:
    /// critically damped, no overshoot; 2 % settling ~2.9 s (translation), ~2.4 s (rotation).
    /// At 1 kHz, `w_n dt` ~ 0.002: the continuous-time design holds.
    fn default() -> Self {
        let k2 = Vector6::new(4.0, 4.0, 4.0, 6.0, 6.0, 6.0);
        Self {
            k1: k2.map(|k: f64| 2.0 * k.sqrt()),
            k2,
        }
    }
}

const K1_FIELDS: [&str; 6] = ["k1.x", "k1.y", "k1.z", "k1.roll", "k1.pitch", "k1.yaw"];
const K2_FIELDS: [&str; 6] = ["k2.x", "k2.y", "k2.z", "k2.roll", "k2.pitch", "k2.yaw"];

impl TaskSpaceGains {
    /// Every gain must be finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (gains, names) in [(&self.k1, &K1_FIELDS), (&self.k2, &K2_FIELDS)] {
            for (k, name) in gains.iter().zip(names.iter()) {
                if !(k.is_finite() && *k > 0.0) {
                    return Err(ParamError::new(name, *k));
                }
            }
        }
        Ok(())
    }
}

/// Measured payload state: pose and twist (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadState {
    /// Position of the origin of F_P (m).
    pub p: Vector3<f64>,
    /// Orientation `R = W_R_P`.
    pub r: Matrix3<f64>,
    /// Twist `[p_dot; omega]`, omega in the world frame.
    pub twist: Vector6<f64>,
}

/// Result of one task-space cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSpaceOutput {
    /// Desired cable wrench on the payload `f_r` (Eq. 35), `[N; N m]`.
    pub f_r: Vector6<f64>,
    /// Commanded acceleration `z_ddot`.
    pub z_ddot: Vector6<f64>,
    /// Pose error `[p_ref - p; log(R_ref R^T)]` (m, rad).
    pub pose_error: Vector6<f64>,
    /// Twist error `x_dot_ref - x_dot`.
    pub twist_error: Vector6<f64>,
}

/// Per-cycle failure of the task-space controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskSpaceError {
    /// An input holds NaN or infinity; names the input.
    NonFinite(&'static str),
}

impl fmt::Display for TaskSpaceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "non-finite task-space input `{what}`"),
        }
    }
}

impl std::error::Error for TaskSpaceError {}

/// Closed-loop inverse dynamics of the payload (Eq. 35).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSpaceController {
    payload: PayloadInertia,
    gains: TaskSpaceGains,
}

impl TaskSpaceController {
    /// Controller for `payload` (validated by its constructor) with validated `gains`.
    pub fn new(payload: PayloadInertia, gains: TaskSpaceGains) -> Result<Self, ParamError> {
        gains.validate()?;
        Ok(Self { payload, gains })
    }

    /// The gains in use.
    pub fn gains(&self) -> &TaskSpaceGains {
        &self.gains
    }

    /// The payload model in use.
    pub fn payload(&self) -> &PayloadInertia {
        &self.payload
    }

    /// Desired payload wrench for the reference `(x_ref, x_dot_ref, x_ddot_ref)` and the
    /// measured state. No allocation.
    pub fn update(
        &self,
        reference: &PayloadMotion,
        state: &PayloadState,
    ) -> Result<TaskSpaceOutput, TaskSpaceError> {
        check_finite("reference.p", reference.p.iter())?;
        check_finite("reference.r", reference.r.iter())?;
        check_finite("reference.twist", reference.twist.iter())?;
        check_finite("reference.accel", reference.accel.iter())?;
        check_finite("state.p", state.p.iter())?;
        check_finite("state.r", state.r.iter())?;
        check_finite("state.twist", state.twist.iter())?;

        let pose_error = pose_error(&reference.p, &reference.r, &state.p, &state.r);
        let twist_error = reference.twist - state.twist;
        let z_ddot = reference.accel
            + self.gains.k1.component_mul(&twist_error)
            + self.gains.k2.component_mul(&pose_error);
        // Eq. 35 with the payload model of Eqs. 16-20 (B_L, C_L, g_L = B_P, C_P, g_P).
        let f_r = self.payload.mass_matrix(&state.r) * z_ddot
            + self.payload.coriolis(&state.r, &state.twist)
            - self.payload.gravity(&state.r);
        Ok(TaskSpaceOutput {
            f_r,
            z_ddot,
            pose_error,
            twist_error,
        })
    }

    /// Gravity-compensation wrench at rest, `-g_P` (for a CoM at the origin of F_P:
    /// `[0, 0, m_P g, 0, 0, 0]`).
    pub fn hover_wrench(&self, r: &Matrix3<f64>) -> Vector6<f64> {
        -self.payload.gravity(r)
    }
}

/// Pose error `[p_ref - p; log(R_ref R^T)]`, both parts in the world frame.
pub fn pose_error(
    p_ref: &Vector3<f64>,
    r_ref: &Matrix3<f64>,
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
) -> Vector6<f64> {
    let ep = p_ref - p;
    let er = rotation_log(&(r_ref * r.transpose()));
    Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z)
}

fn check_finite<'a>(
    what: &'static str,
    mut values: impl Iterator<Item = &'a f64>,
) -> Result<(), TaskSpaceError> {
    if values.all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(TaskSpaceError::NonFinite(what))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_model::{rotation_exp, rotation_from_rpy};

    fn payload() -> PayloadInertia {
        // The default 1.5 kg box (0.4 x 0.3 x 0.2 m), CoM at the origin of F_P.
        PayloadInertia::solid_box(1.5, Vector3::new(0.4, 0.3, 0.2)).unwrap()
    }

    fn at_rest(p: Vector3<f64>, r: Matrix3<f64>) -> PayloadMotion {
        PayloadMotion {
            p,
            r,
            twist: Vector6::zeros(),
            accel: Vector6::zeros(),
        }
    }

    fn state_of(m: &PayloadMotion) -> PayloadState {
        PayloadState {
            p: m.p,
            r: m.r,
            twist: m.twist,
        }
    }

    #[test]
    fn default_gains_are_critically_damped() {
        let g = TaskSpaceGains::default();
        // Damping ratio K1 / (2 sqrt(K2)) = 1 on every axis.
        let zeta = g.k1.component_div(&g.k2.map(|k: f64| 2.0 * k.sqrt()));
        assert!((zeta - Vector6::repeat(1.0)).amax() < 1e-15);
        assert_eq!(g.k2, Vector6::new(4.0, 4.0, 4.0, 6.0, 6.0, 6.0));
    }

    #[test]
    fn invalid_gains_are_named() {
        let mut g = TaskSpaceGains::default();
        g.k2[4] = -1.0;
        let e = TaskSpaceController::new(payload(), g).unwrap_err();
        assert_eq!((e.field, e.value), ("k2.pitch", -1.0));
        let mut g = TaskSpaceGains::default();
        g.k1[0] = f64::NAN;
        assert_eq!(
            TaskSpaceController::new(payload(), g).unwrap_err().field,
            "k1.x"
        );
    }

    #[test]
    fn hover_with_zero_error_is_pure_gravity_compensation() {
        let c = TaskSpaceController::new(payload(), TaskSpaceGains::default()).unwrap();
        let reference = at_rest(
            Vector3::new(1.0, -2.0, 1.5),
            rotation_from_rpy(&Vector3::new(0.1, -0.2, 0.8)),
        );
        let out = c.update(&reference, &state_of(&reference)).unwrap();
        let weight = 1.5 * 9.81;
        assert!((out.f_r - Vector6::new(0.0, 0.0, weight, 0.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(out.pose_error.norm() < 1e-15);
        assert!((c.hover_wrench(&reference.r) - out.f_r).norm() < 1e-12);
    }

    #[test]
    fn position_and_velocity_errors_give_restoring_forces() {
        let c = TaskSpaceController::new(payload(), TaskSpaceGains::default()).unwrap();
        let reference = at_rest(Vector3::new(0.0, 0.0, 1.0), Matrix3::identity());
        // Payload 0.1 m too far along +x: force toward -x, -m K2 0.1 = -0.6 N.
        let mut s = state_of(&reference);
        s.p.x += 0.1;
        let f = c.update(&reference, &s).unwrap().f_r;
        assert!((f.x - (-1.5 * 4.0 * 0.1)).abs() < 1e-12);
        assert!((f.z - 1.5 * 9.81).abs() < 1e-12 && f.y.abs() < 1e-12);
        // Payload 0.05 m too low: extra lift m K2 0.05.
        let mut s = state_of(&reference);
        s.p.z -= 0.05;
        let f = c.update(&reference, &s).unwrap().f_r;
        assert!((f.z - 1.5 * (9.81 + 4.0 * 0.05)).abs() < 1e-12);
        // Moving at +0.2 m/s along y: damping force -m K1 0.2 along y.
        let mut s = state_of(&reference);
        s.twist[1] = 0.2;
        let f = c.update(&reference, &s).unwrap().f_r;
        assert!((f.y - (-1.5 * 4.0 * 0.2)).abs() < 1e-12);
    }

    #[test]
    fn orientation_offset_gives_restoring_moment_in_world_frame() {
        let p = payload();
        let c = TaskSpaceController::new(p, TaskSpaceGains::default()).unwrap();
        let r_ref = rotation_from_rpy(&Vector3::new(0.2, 0.1, -0.7));
        let reference = at_rest(Vector3::zeros(), r_ref);
        for delta in [
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.0, -0.2, 0.0),
            Vector3::new(0.0, 0.0, 0.3),
            Vector3::new(0.1, 0.2, -0.1),
        ] {
            // Payload rotated by delta (world frame) away from the reference.
            let mut s = state_of(&reference);
            s.r = rotation_exp(&delta) * r_ref;
            let out = c.update(&reference, &s).unwrap();
            let e_r = out.pose_error.fixed_rows::<3>(3).into_owned();
            assert!((e_r + delta).norm() < 1e-12, "error is exactly -delta");
            let moment = out.f_r.fixed_rows::<3>(3).into_owned();
            let expected = p.h_p(&s.r) * (-delta * 6.0);
            assert!((moment - expected).norm() < 1e-12);
            assert!(moment.dot(&delta) < 0.0, "moment opposes the offset");
        }
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let c = TaskSpaceController::new(payload(), TaskSpaceGains::default()).unwrap();
        let reference = at_rest(Vector3::zeros(), Matrix3::identity());
        let mut s = state_of(&reference);
        s.twist[3] = f64::NAN;
        assert_eq!(
            c.update(&reference, &s),
            Err(TaskSpaceError::NonFinite("state.twist"))
        );
    }

    /// Eq. 35 applied to the model of Eq. 16 (wrench realised exactly, CoM offset from the
    /// origin of F_P) makes each error axis the critically damped system
    /// `e(t) = e0 (1 + w t) exp(-w t)`, `w = sqrt(K2)`: no overshoot.
    #[test]
    fn closed_loop_payload_follows_the_critically_damped_response() {
        let p = PayloadInertia::new(
            1.5,
            Matrix3::from_diagonal(&Vector3::new(0.016, 0.025, 0.031)),
            Vector3::new(0.03, -0.02, -0.05),
        )
        .unwrap();
        let gains = TaskSpaceGains::default();
        let c = TaskSpaceController::new(p, gains).unwrap();
        let r_ref = rotation_from_rpy(&Vector3::new(0.0, 0.0, 0.4));
        let reference = at_rest(Vector3::new(0.0, 0.0, 1.0), r_ref);
        // 0.2 m along x and 0.3 rad about a fixed world axis.
        let axis = Vector3::new(1.0, 1.0, 0.0).normalize();
        let (e0_p, e0_r) = (0.2, 0.3);
        let mut s = state_of(&reference);
        s.p.x -= e0_p;
        s.r = rotation_exp(&(axis * -e0_r)) * r_ref;
        let dt = 1e-4;
        let (wp, wr) = (gains.k2[0].sqrt(), gains.k2[3].sqrt());
        let mut max_dev: f64 = 0.0;
        let (mut min_ep, mut min_er) = (f64::MAX, f64::MAX);
        for k in 1..=40_000 {
            let out = c.update(&reference, &s).unwrap();
            let acc = p.acceleration(&s.r, &s.twist, &out.f_r).unwrap();
            // Semi-implicit Euler; attitude by the exact rotation over the step.
            s.twist += acc * dt;
            s.p += s.twist.fixed_rows::<3>(0) * dt;
            s.r = rotation_exp(&(s.twist.fixed_rows::<3>(3) * dt)) * s.r;
            let t = k as f64 * dt;
            let e = pose_error(&reference.p, &reference.r, &s.p, &s.r);
            let ep = e0_p * (1.0 + wp * t) * (-wp * t).exp();
            let er = e0_r * (1.0 + wr * t) * (-wr * t).exp();
            let e_r = e.fixed_rows::<3>(3).into_owned();
            max_dev = max_dev
                .max((e.x - ep).abs())
                .max((e_r - axis * er).norm())
                .max(e.y.abs())
                .max(e.z.abs());
            min_ep = min_ep.min(e.x);
            min_er = min_er.min(e_r.dot(&axis));
        }
        assert!(
            max_dev < 2e-4,
            "deviation from the analytic response {max_dev}"
        );
        assert!(
            min_ep > -1e-4 && min_er > -1e-4,
            "no overshoot: {min_ep} {min_er}"
        );
        // After 4 s: 0.3 % of the position offset, 0.06 % of the orientation offset left.
        let e = pose_error(&reference.p, &reference.r, &s.p, &s.r);
        assert!(
            e.x.abs() < 0.004 * e0_p,
            "position error after 4 s: {}",
            e.x
        );
        assert!(
            e.fixed_rows::<3>(3).norm() < 0.001 * e0_r,
            "orientation error after 4 s: {e:?}"
        );
    }
}
