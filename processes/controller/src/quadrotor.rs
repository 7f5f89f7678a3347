//! Joint-space controller of 4.3.2, one per UAV: outer position loop (thrust and desired
//! roll/pitch) and inner attitude loop (Eq. 44).
//!
//! World frame z up; body frame north-west-up, thrust `tau` along body +z; `R = W_R_Q` with
//! roll-pitch-yaw `v = (phi, theta, psi)`, `R = Rz(psi) Ry(theta) Rx(phi)`; body rates `omega`.
//! `n` is the unit cable direction from the payload to this UAV and `t_r` its reference tension:
//! the cable pulls the UAV with `-t_r n`. Units: m, s, N, N m, rad.
//!
//! Outer loop. `y_ddot = a_ddot_ref + k1 (a_dot_ref - a_dot) + k2 (a_ref - a)`. Eq. 23 with
//! `a_ddot = y_ddot` requires the thrust vector `F = tau R e3 = m y_ddot + m g e3 + n t_r`
//! (the printed Eq. 43 has `-m g` and `-[n t_r]`: sign slips, see `paper-notes.md`).
//! - Thrust, as in the paper, sized for the vertical component at the current attitude:
//!   `tau = F_z / (cos(phi) cos(theta))`, `cos(phi) cos(theta) = [R]_33`.
//! - Desired roll/pitch: with `R e3 = Rz(psi) (sin(theta) cos(phi), -sin(phi), cos(theta) cos(phi))`
//!   and `F' = Rz(psi)^T F` (thrust vector in the yaw-aligned frame), `tau R e3 = F` gives
//!   `phi_r = asin(-F'_y / |F|)`, `theta_r = atan2(F'_x, F'_z)`. The paper's matrix `T` has the
//!   second row `(sin psi, cos psi)`; from the derivation it is `(sin psi, -cos psi)`: a positive
//!   roll turns body z toward -y, so a thrust toward +y needs a negative roll.
//! - Limits: the horizontal part of `F` is scaled down so the tilt stays within `max_tilt`,
//!   `F_z <= 0` (demanded descent faster than free fall) gives zero thrust and a level attitude,
//!   the divisor `[R]_33` is floored at `cos(max_tilt)` (zero thrust when upside down) and the
//!   thrust is clamped to `[0, tau_max]`.
//!
//! Inner loop (Eq. 44): `zeta = J (-k_d omega + k_p E(v)^-1 (v_r - v)) + omega x J omega`, with
//! the angle errors wrapped to `[-pi, pi)`. The added gyroscopic term cancels the `-omega x J omega`
//! of Eq. 24, so that `omega_dot = -k_d omega + k_p E^-1 (v_r - v)` exactly (for the controller's
//! `J`): each axis is then a decoupled linear second-order loop, also while the UAV yaws; the
//! near-hover analysis of the paper's ref. 26 drops it because it is second order in `omega`.

use acts_model::{
    GRAVITY, ParamError, QuadrotorModel, rpy_from_rotation, rpy_rate_matrix_inverse, wrap_angle,
};
use nalgebra::{Matrix3, Vector3};
use std::fmt;

/// Gains of the outer (world x, y, z) and inner (body roll, pitch, yaw) loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorGains {
    /// Outer velocity gains `k1` (1/s).
    pub k1: Vector3<f64>,
    /// Outer position gains `k2` (1/s^2).
    pub k2: Vector3<f64>,
    /// Inner attitude gains `k_p` (1/s^2).
    pub kp: Vector3<f64>,
    /// Inner rate gains `k_d` (1/s).
    pub kd: Vector3<f64>,
}

impl Default for QuadrotorGains {
    /// Outer loop: `w_n = 3.5 rad/s`, critically damped (`k2 = 12.25`, `k1 = 7`): 2 % settling
    /// ~1.7 s, no overshoot with an ideal inner loop (the measured step response with the
    /// inner loop below stays under 1 %, see the tests). It is faster than the payload loop
    /// (2-2.45 rad/s) whose cable forces it realises.
    /// Inner loop: roll/pitch `w_n = 35 rad/s` (10x the outer loop), critically damped
    /// (`k_p = 1225`, `k_d = 70`); yaw, which does not move the thrust, `w_n = 15 rad/s`
    /// (`k_p = 225`, `k_d = 30`). At 1 kHz, `w_n dt <= 0.035`: the continuous design holds.
    fn default() -> Self {
        let outer = 3.5;
        let (roll_pitch, yaw) = (35.0, 15.0);
        Self {
            k1: Vector3::repeat(2.0 * outer),
            k2: Vector3::repeat(outer * outer),
            kp: Vector3::new(roll_pitch * roll_pitch, roll_pitch * roll_pitch, yaw * yaw),
            kd: Vector3::new(2.0 * roll_pitch, 2.0 * roll_pitch, 2.0 * yaw),
        }
    }
}

/// Parameters of one UAV's controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorParams {
    /// UAV mass `m_i` (kg).
    pub mass: f64,
    /// The controller's inertia `J_i` (kg m^2, body frame).
    pub inertia: Matrix3<f64>,
    /// Loop gains.
    pub gains: QuadrotorGains,
    /// Maximum thrust `tau_max` (N).
    pub tau_max: f64,
    /// Maximum tilt of the commanded thrust from vertical (rad), in `(0, pi/2)`.
    pub max_tilt: f64,
    /// Desired yaw `psi_r` (rad), held constant.
    pub yaw_ref: f64,
    /// Add `omega x J omega` to the torque (cancels the gyroscopic term of Eq. 24).
    pub gyroscopic_compensation: bool,
}

impl Default for QuadrotorParams {
    /// The UAV of section 5: mass 0.7368 kg, the controller's inertia
    /// diag(0.005131, 0.005185, 0.009955) kg m^2 (the true one differs slightly).
    /// `tau_max = 20 N` (~2.8x the weight: covers the weight plus a 10 N cable at the top of
    /// the tension range). `max_tilt = 45 deg`: the nominal tilt at 40 deg cable elevation is
    /// ~14 deg and ~29 deg at 20 deg elevation. Yaw held at 0, gyroscopic compensation on.
    fn default() -> Self {
        Self {
            mass: 0.7368,
            inertia: Matrix3::from_diagonal(&Vector3::new(0.005131, 0.005185, 0.009955)),
            gains: QuadrotorGains::default(),
            tau_max: 20.0,
            max_tilt: 45f64.to_radians(),
            yaw_ref: 0.0,
            gyroscopic_compensation: true,
        }
    }
}

/// Reference of one anchor (subvectors of `chi_ref`, `chi_dot_ref`, `chi_ddot_ref`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorReference {
    /// `a_ref` (m).
    pub a: Vector3<f64>,
    /// `a_dot_ref` (m/s).
    pub a_dot: Vector3<f64>,
    /// `a_ddot_ref` (m/s^2).
    pub a_ddot: Vector3<f64>,
}

/// Measured state of one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorState {
    /// Anchor position `a` (m).
    pub a: Vector3<f64>,
    /// Anchor velocity `a_dot` (m/s).
    pub a_dot: Vector3<f64>,
    /// Attitude `R = W_R_Q`.
    pub r: Matrix3<f64>,
    /// Body angular velocity `Q_omega` (rad/s).
    pub omega: Vector3<f64>,
}

/// Output of the outer loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterLoopOutput {
    /// Thrust `tau` (N), within `[0, tau_max]`.
    pub thrust: f64,
    /// Desired roll-pitch-yaw `v_r` (rad).
    pub attitude_ref: Vector3<f64>,
    /// Desired acceleration `y_ddot` (m/s^2).
    pub y_ddot: Vector3<f64>,
    /// Desired thrust vector `F = m y_ddot + m g e3 + n t_r` after the tilt limit (N).
    pub thrust_vector: Vector3<f64>,
    /// The tilt limit scaled down the horizontal thrust.
    pub tilt_limited: bool,
    /// The thrust hit 0 or `tau_max`.
    pub thrust_saturated: bool,
}

/// Commands for one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorCommand {
    /// Thrust `tau` (N).
    pub thrust: f64,
    /// Body torque `zeta` (N m).
    pub torque: Vector3<f64>,
    /// Desired roll-pitch-yaw `v_r` (rad).
    pub attitude_ref: Vector3<f64>,
    /// Desired acceleration `y_ddot` (m/s^2).
    pub y_ddot: Vector3<f64>,
    /// The tilt limit was active.
    pub tilt_limited: bool,
    /// The thrust was clamped.
    pub thrust_saturated: bool,
}

/// Per-cycle failure of the quadrotor controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuadrotorError {
    /// An input holds NaN or infinity; names the input.
    NonFinite(&'static str),
}

impl fmt::Display for QuadrotorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "non-finite quadrotor input `{what}`"),
        }
    }
}

impl std::error::Error for QuadrotorError {}

/// Outer/inner loop controller of one UAV (4.3.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorController {
    params: QuadrotorParams,
    model: QuadrotorModel,
    cos_max_tilt: f64,
    tan_max_tilt: f64,
}

const GAIN_FIELDS: [[&str; 3]; 4] = [
    ["gains.k1.x", "gains.k1.y", "gains.k1.z"],
    ["gains.k2.x", "gains.k2.y", "gains.k2.z"],
    ["gains.kp.roll", "gains.kp.pitch", "gains.kp.yaw"],
    ["gains.kd.roll", "gains.kd.pitch", "gains.kd.yaw"],
];

impl QuadrotorController {
    /// Validates the parameters: mass and inertia (rigid-body valid), positive finite gains,
    /// `tau_max > 0`, `max_tilt` in `(0, pi/2)`, finite `yaw_ref`.
    pub fn new(params: QuadrotorParams) -> Result<Self, ParamError> {
        let model = QuadrotorModel::new(params.mass, params.inertia)?;
        let g = &params.gains;
        for (gains, names) in [g.k1, g.k2, g.kp, g.kd].iter().zip(GAIN_FIELDS.iter()) {
            for (k, name) in gains.iter().zip(names.iter()) {
                if !(k.is_finite() && *k > 0.0) {
                    return Err(ParamError::new(name, *k));
                }
            }
        }
        if !(params.tau_max.is_finite() && params.tau_max > 0.0) {
            return Err(ParamError::new("tau_max", params.tau_max));
        }
        if !(params.max_tilt > 0.0 && params.max_tilt < std::f64::consts::FRAC_PI_2) {
            return Err(ParamError::new("max_tilt", params.max_tilt));
        }
        if !params.yaw_ref.is_finite() {
            return Err(ParamError::new("yaw_ref", params.yaw_ref));
        }
        Ok(Self {
            params,
            model,
            cos_max_tilt: params.max_tilt.cos(),
            tan_max_tilt: params.max_tilt.tan(),
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &QuadrotorParams {
        &self.params
    }

    /// The controller's own model of the UAV (Eqs. 23-24, controller inertia).
    pub fn model(&self) -> &QuadrotorModel {
        &self.model
    }

    /// Outer position loop: desired acceleration, thrust and desired attitude.
    pub fn outer_loop(
        &self,
        reference: &AnchorReference,
        state: &QuadrotorState,
        n: &Vector3<f64>,
        t_r: f64,
    ) -> OuterLoopOutput {
        let g = &self.params.gains;
        let m = self.params.mass;
        let y_ddot = reference.a_ddot
            + g.k1.component_mul(&(reference.a_dot - state.a_dot))
            + g.k2.component_mul(&(reference.a - state.a));
        // Eq. 23 solved for the thrust vector (signs corrected, see the module doc).
        let mut f = y_ddot * m + Vector3::z() * (m * GRAVITY) + n * t_r;
        let psi = rpy_from_rotation(&state.r).z;
        let yaw_ref = self.params.yaw_ref;

        if f.z <= 0.0 {
            return OuterLoopOutput {
                thrust: 0.0,
                attitude_ref: Vector3::new(0.0, 0.0, yaw_ref),
                y_ddot,
                thrust_vector: Vector3::zeros(),
                tilt_limited: false,
                thrust_saturated: true,
            };
        }
        let horizontal = f.x.hypot(f.y);
        let horizontal_max = f.z * self.tan_max_tilt;
        let tilt_limited = horizontal > horizontal_max;
        if tilt_limited {
            let s = horizontal_max / horizontal;
            f.x *= s;
            f.y *= s;
        }
        // Thrust vector in the yaw-aligned frame, F' = Rz(psi)^T F.
        let (sp, cp) = psi.sin_cos();
        let fx = cp * f.x + sp * f.y;
        let fy = -sp * f.x + cp * f.y;
        let phi_r = (-fy / f.norm()).clamp(-1.0, 1.0).asin();
        let theta_r = fx.atan2(f.z);

        // tau = F_z / (cos(phi) cos(theta)) at the current attitude.
        let c_tilt = state.r[(2, 2)];
        let raw = if c_tilt > 0.0 {
            f.z / c_tilt.max(self.cos_max_tilt)
        } else {
            0.0
        };
        let thrust = raw.clamp(0.0, self.params.tau_max);
        OuterLoopOutput {
            thrust,
            attitude_ref: Vector3::new(phi_r, theta_r, yaw_ref),
            y_ddot,
            thrust_vector: f,
            tilt_limited,
            thrust_saturated: thrust != raw || c_tilt <= 0.0,
        }
    }

    /// Inner attitude loop (Eq. 44 plus the gyroscopic compensation): body torque (N m).
    pub fn inner_loop(
        &self,
        attitude_ref: &Vector3<f64>,
        r: &Matrix3<f64>,
        omega: &Vector3<f64>,
    ) -> Vector3<f64> {
        let g = &self.params.gains;
        let j = &self.params.inertia;
        let v = rpy_from_rotation(r);
        let e = Vector3::new(
            wrap_angle(attitude_ref.x - v.x),
            wrap_angle(attitude_ref.y - v.y),
            wrap_angle(attitude_ref.z - v.z),
        );
        let u = -g.kd.component_mul(omega) + g.kp.component_mul(&(rpy_rate_matrix_inverse(&v) * e));
        let mut zeta = j * u;
        if self.params.gyroscopic_compensation {
            zeta += omega.cross(&(j * omega));
        }
        zeta
    }

    /// One control cycle: thrust and body torque. No allocation.
    pub fn update(
        &self,
        reference: &AnchorReference,
        state: &QuadrotorState,
        n: &Vector3<f64>,
        t_r: f64,
    ) -> Result<QuadrotorCommand, QuadrotorError> {
        let checks: [(&'static str, &[f64]); 10] = [
            ("reference.a", reference.a.as_slice()),
            ("reference.a_dot", reference.a_dot.as_slice()),
            ("reference.a_ddot", reference.a_ddot.as_slice()),
            ("state.a", state.a.as_slice()),
            ("state.a_dot", state.a_dot.as_slice()),
            ("state.r", state.r.as_slice()),
            ("state.omega", state.omega.as_slice()),
            ("n", n.as_slice()),
            ("t_r", core::slice::from_ref(&t_r)),
            ("yaw_ref", core::slice::from_ref(&self.params.yaw_ref)),
        ];
        for (what, values) in checks {
            if !values.iter().all(|v| v.is_finite()) {
                return Err(QuadrotorError::NonFinite(what));
            }
        }
        let outer = self.outer_loop(reference, state, n, t_r);
        let torque = self.inner_loop(&outer.attitude_ref, &state.r, &state.omega);
        Ok(QuadrotorCommand {
            thrust: outer.thrust,
            torque,
            attitude_ref: outer.attitude_ref,
            y_ddot: outer.y_ddot,
            tilt_limited: outer.tilt_limited,
            thrust_saturated: outer.thrust_saturated,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_model::{direction_from_angles, rotation_exp, rotation_from_rpy, rotation_log};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const M: f64 = 0.7368;

    /// True UAV of section 5 (the controller uses a slightly different inertia).
    fn true_uav() -> QuadrotorModel {
        QuadrotorModel::new(
            M,
            Matrix3::from_diagonal(&Vector3::new(0.005095, 0.005217, 0.009955)),
        )
        .unwrap()
    }

    fn hold(a: Vector3<f64>) -> AnchorReference {
        AnchorReference {
            a,
            a_dot: Vector3::zeros(),
            a_ddot: Vector3::zeros(),
        }
    }

    fn at_rest(a: Vector3<f64>, r: Matrix3<f64>) -> QuadrotorState {
        QuadrotorState {
            a,
            a_dot: Vector3::zeros(),
            r,
            omega: Vector3::zeros(),
        }
    }

    /// Nominal cable: elevation 40 deg, tension carrying 1/8 of the 1.5 kg payload's weight.
    fn nominal_cable(azimuth: f64) -> (Vector3<f64>, f64) {
        let eta = 40f64.to_radians();
        (
            direction_from_angles(eta, azimuth),
            1.5 * GRAVITY / 8.0 / eta.sin(),
        )
    }

    /// Semi-implicit Euler on Eqs. 23-24 of the true UAV with a fixed cable force.
    fn step(
        plant: &QuadrotorModel,
        s: &mut QuadrotorState,
        cmd: &QuadrotorCommand,
        n: &Vector3<f64>,
        t: f64,
        dt: f64,
    ) {
        s.a_dot += plant.translational_acceleration(&s.r, cmd.thrust, n, t) * dt;
        s.a += s.a_dot * dt;
        s.omega += plant.angular_acceleration(&s.omega, &cmd.torque) * dt;
        s.r *= rotation_exp(&(s.omega * dt));
    }

    #[test]
    fn default_gains_are_critically_damped_and_separated() {
        let g = QuadrotorGains::default();
        // Damping ratios k1 / (2 sqrt(k2)) and kd / (2 sqrt(kp)) are 1.
        let zeta_outer = g.k1.component_div(&g.k2.map(|k: f64| 2.0 * k.sqrt()));
        let zeta_inner = g.kd.component_div(&g.kp.map(|k: f64| 2.0 * k.sqrt()));
        assert!((zeta_outer - Vector3::repeat(1.0)).amax() < 1e-15);
        assert!((zeta_inner - Vector3::repeat(1.0)).amax() < 1e-15);
        // Roll/pitch loop 10x the position loop.
        assert!((g.kp[0].sqrt() / g.k2[0].sqrt() - 10.0).abs() < 1e-12);
        assert!(QuadrotorController::new(QuadrotorParams::default()).is_ok());
    }

    #[test]
    fn hover_thrust_balances_weight_and_vertical_pull_and_leans_away_from_payload() {
        let c = QuadrotorController::new(QuadrotorParams::default()).unwrap();
        // Cable from the payload up and out to +x: it pulls the UAV toward -x and down.
        let (n, t) = nominal_cable(0.0);
        let a = Vector3::new(1.0, 0.0, 2.0);
        let cmd = c
            .update(&hold(a), &at_rest(a, Matrix3::identity()), &n, t)
            .unwrap();
        // Level UAV at rest: tau = m g + t n_z.
        assert!((cmd.thrust - (M * GRAVITY + t * n.z)).abs() < 1e-12);
        // Desired tilt: thrust toward +x, atan(t n_x / (m g + t n_z)) ~ 13.6 deg of pitch.
        let pitch = (t * n.x).atan2(M * GRAVITY + t * n.z);
        assert!((cmd.attitude_ref - Vector3::new(0.0, pitch, 0.0)).norm() < 1e-12);
        assert!((pitch.to_degrees() - 13.6).abs() < 0.1);
        let thrust_dir = rotation_from_rpy(&cmd.attitude_ref) * Vector3::z();
        assert!(thrust_dir.x > 0.2 && thrust_dir.y.abs() < 1e-12);
        assert!(!cmd.tilt_limited && !cmd.thrust_saturated);
        // Already at that attitude, tau R e3 balances weight and cable exactly.
        let r = rotation_from_rpy(&cmd.attitude_ref);
        let cmd = c.update(&hold(a), &at_rest(a, r), &n, t).unwrap();
        let net = c.model().translational_acceleration(&r, cmd.thrust, &n, t);
        assert!(net.norm() < 1e-12);
        assert!(cmd.torque.norm() < 1e-12, "no attitude error, no torque");
    }

    #[test]
    fn roll_sign_for_a_cable_pulling_toward_minus_y() {
        // Cable toward +y pulls the UAV to -y; thrust must tilt to +y, i.e. NEGATIVE roll
        // (the printed T matrix of 4.3.2 would give a positive one).
        let c = QuadrotorController::new(QuadrotorParams::default()).unwrap();
        let (n, t) = nominal_cable(std::f64::consts::FRAC_PI_2);
        let a = Vector3::zeros();
        let out = c.outer_loop(&hold(a), &at_rest(a, Matrix3::identity()), &n, t);
        assert!(out.attitude_ref.x < -0.2 && out.attitude_ref.y.abs() < 1e-12);
        let dir = rotation_from_rpy(&out.attitude_ref) * Vector3::z();
        assert!(dir.y > 0.2 && dir.x.abs() < 1e-12);
    }

    #[test]
    fn thrust_vector_realises_eq_23_for_any_yaw() {
        // At the commanded attitude, tau R e3 = m y_ddot + m g e3 + n t_r, so Eq. 23 gives
        // a_ddot = y_ddot exactly.
        let mut rng = ChaCha8Rng::seed_from_u64(0xAC75);
        let mut checked = 0;
        for _ in 0..500 {
            let yaw = rng.random_range(-3.1..3.1);
            let params = QuadrotorParams {
                yaw_ref: yaw,
                ..QuadrotorParams::default()
            };
            let c = QuadrotorController::new(params).unwrap();
            let n = direction_from_angles(rng.random_range(0.3..1.3), rng.random_range(-3.1..3.1));
            let t = rng.random_range(0.1..10.0);
            let reference = AnchorReference {
                a: Vector3::new(
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.2..0.2),
                ),
                a_dot: Vector3::new(
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.3..0.3),
                ),
                a_ddot: Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ),
            };
            let mut s = at_rest(
                Vector3::zeros(),
                rotation_from_rpy(&Vector3::new(0.0, 0.0, yaw)),
            );
            let first = c.outer_loop(&reference, &s, &n, t);
            if first.tilt_limited || first.thrust_saturated {
                continue;
            }
            // Same demand with the UAV at the commanded attitude.
            s.r = rotation_from_rpy(&first.attitude_ref);
            let out = c.outer_loop(&reference, &s, &n, t);
            assert!((out.attitude_ref - first.attitude_ref).norm() < 1e-9);
            let f = out.y_ddot * M + Vector3::z() * (M * GRAVITY) + n * t;
            assert!((s.r * Vector3::z() * out.thrust - f).norm() < 1e-9 * (1.0 + f.norm()));
            let acc = c
                .model()
                .translational_acceleration(&s.r, out.thrust, &n, t);
            assert!((acc - out.y_ddot).norm() < 1e-9);
            checked += 1;
        }
        assert!(checked > 300, "only {checked} unsaturated cases");
    }

    #[test]
    fn limits_tilt_thrust_and_free_fall() {
        let c = QuadrotorController::new(QuadrotorParams::default()).unwrap();
        let a = Vector3::zeros();
        let n = Vector3::z();
        // 3 m too far along -x: the tilt is capped at 45 deg, the vertical force kept.
        let out = c.outer_loop(
            &hold(a),
            &at_rest(Vector3::new(-3.0, 0.0, 0.0), Matrix3::identity()),
            &n,
            1.0,
        );
        assert!(out.tilt_limited);
        let dir = rotation_from_rpy(&out.attitude_ref) * Vector3::z();
        assert!((dir.z.acos() - 45f64.to_radians()).abs() < 1e-12 && dir.x > 0.0);
        assert!((out.thrust_vector.z - (M * GRAVITY + 1.0)).abs() < 1e-12);
        // 5 m too low: thrust clamped to tau_max.
        let out = c.outer_loop(
            &hold(a),
            &at_rest(Vector3::new(0.0, 0.0, -5.0), Matrix3::identity()),
            &n,
            1.0,
        );
        assert!(out.thrust_saturated && out.thrust == 20.0);
        // 5 m too high and no cable: more than free fall demanded: zero thrust, level.
        let out = c.outer_loop(
            &hold(a),
            &at_rest(Vector3::new(0.0, 0.0, 5.0), Matrix3::identity()),
            &n,
            0.0,
        );
        assert!(out.thrust_saturated && out.thrust == 0.0);
        assert_eq!(out.attitude_ref, Vector3::zeros());
        // Upside down: no thrust.
        let flipped = rotation_from_rpy(&Vector3::new(3.0, 0.0, 0.0));
        let out = c.outer_loop(&hold(a), &at_rest(a, flipped), &n, 1.0);
        assert_eq!(out.thrust, 0.0);
    }

    #[test]
    fn invalid_parameters_and_inputs() {
        let bad = |f: fn(&mut QuadrotorParams)| {
            let mut p = QuadrotorParams::default();
            f(&mut p);
            QuadrotorController::new(p).unwrap_err()
        };
        assert_eq!(bad(|p| p.mass = 0.0).field, "mass");
        assert_eq!(bad(|p| p.gains.kp[2] = -1.0).field, "gains.kp.yaw");
        assert_eq!(bad(|p| p.gains.k1[1] = f64::INFINITY).field, "gains.k1.y");
        assert_eq!(bad(|p| p.tau_max = 0.0).field, "tau_max");
        assert_eq!(bad(|p| p.max_tilt = 1.6).field, "max_tilt");
        assert_eq!(bad(|p| p.yaw_ref = f64::NAN).field, "yaw_ref");
        assert_eq!(bad(|p| p.inertia = Matrix3::zeros()).field, "inertia");
        let c = QuadrotorController::new(QuadrotorParams::default()).unwrap();
        let a = Vector3::zeros();
        let s = at_rest(a, Matrix3::identity());
        assert_eq!(
            c.update(&hold(a), &s, &Vector3::z(), f64::NAN),
            Err(QuadrotorError::NonFinite("t_r"))
        );
        let mut s2 = s;
        s2.omega.y = f64::INFINITY;
        assert_eq!(
            c.update(&hold(a), &s2, &Vector3::z(), 1.0),
            Err(QuadrotorError::NonFinite("state.omega"))
        );
    }

    #[test]
    fn gyroscopic_compensation_makes_the_attitude_loop_linear() {
        // With the model's own inertia, omega_dot = -kd omega + kp E^-1 (v_r - v) exactly,
        // even while yawing at 6 rad/s; without the term the yaw rate couples roll and pitch.
        let params = QuadrotorParams::default();
        let c = QuadrotorController::new(params).unwrap();
        let omega = Vector3::new(0.5, -0.8, 6.0);
        let v = Vector3::new(0.1, -0.05, 0.3);
        let r = rotation_from_rpy(&v);
        let v_r = Vector3::new(0.0, 0.1, 0.0);
        let zeta = c.inner_loop(&v_r, &r, &omega);
        let g = params.gains;
        let designed = -g.kd.component_mul(&omega)
            + g.kp
                .component_mul(&(rpy_rate_matrix_inverse(&v) * (v_r - v)));
        let omega_dot = c.model().angular_acceleration(&omega, &zeta);
        assert!((omega_dot - designed).norm() < 1e-9 * designed.norm());
        let off = QuadrotorController::new(QuadrotorParams {
            gyroscopic_compensation: false,
            ..params
        })
        .unwrap();
        let omega_dot = off
            .model()
            .angular_acceleration(&omega, &off.inner_loop(&v_r, &r, &omega));
        assert!(
            (omega_dot - designed).norm() > 1.0,
            "the coupling is not negligible"
        );
    }

    #[test]
    fn inner_loop_removes_a_10_degree_error_within_1_s_with_the_true_inertia() {
        let c = QuadrotorController::new(QuadrotorParams::default()).unwrap();
        let plant = true_uav();
        let ten = 10f64.to_radians();
        let axes = [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(1.0, -1.0, 1.0).normalize(),
        ];
        for axis in axes {
            let mut r = rotation_exp(&(axis * ten));
            let mut omega = Vector3::zeros();
            let target = Vector3::zeros();
            let dt = 1e-4;
            let mut torque = Vector3::zeros();
            for k in 0..10_000 {
                if k % 10 == 0 {
                    torque = c.inner_loop(&target, &r, &omega); // 1 kHz
                }
                omega += plant.angular_acceleration(&omega, &torque) * dt;
                r *= rotation_exp(&(omega * dt));
            }
            let err = rotation_log(&r).norm().to_degrees();
            assert!(err < 0.5, "axis {axis:?}: {err} deg after 1 s");
        }
    }

    /// One UAV hanging from a cable of fixed tension (the controller knows it): from 0.2 m off
    /// the reference it converges with a settling time under 2 s and overshoot under 5 %.
    #[test]
    fn closed_loop_position_step_with_fixed_cable_tension() {
        let c = QuadrotorController::new(QuadrotorParams::default()).unwrap();
        let plant = true_uav();
        let (n, t) = nominal_cable(0.6);
        let a_ref = Vector3::new(0.8, 0.5, 2.0);
        let offsets = [
            Vector3::new(0.2, 0.0, 0.0),
            Vector3::new(0.0, -0.2, 0.0),
            Vector3::new(0.0, 0.0, 0.2),
            Vector3::new(-0.2, 0.2, -0.2).normalize() * 0.2,
        ];
        for offset in offsets {
            // Start level and at rest, 0.2 m away.
            let mut s = at_rest(a_ref + offset, Matrix3::identity());
            let dir = offset.normalize();
            let (dt, substeps) = (1e-3, 10);
            let mut overshoot: f64 = 0.0;
            let mut last_outside = 0.0;
            for k in 0..5000 {
                let cmd = c.update(&hold(a_ref), &s, &n, t).unwrap();
                for _ in 0..substeps {
                    step(&plant, &mut s, &cmd, &n, t, dt / substeps as f64);
                }
                let time = (k + 1) as f64 * dt;
                let e = s.a - a_ref;
                overshoot = overshoot.max(-e.dot(&dir));
                if e.norm() > 0.02 * 0.2 {
                    last_outside = time;
                }
            }
            let e = (s.a - a_ref).norm();
            assert!(e < 1e-4, "offset {offset:?}: final error {e}");
            assert!(
                last_outside < 2.0,
                "offset {offset:?}: 2 % settling at {last_outside} s"
            );
            assert!(
                overshoot < 0.05 * 0.2,
                "offset {offset:?}: overshoot {overshoot} m"
            );
            println!(
                "offset {offset:?}: settling {last_outside:.3} s, overshoot {:.2} %",
                overshoot / 0.2 * 100.0
            );
        }
    }
}
