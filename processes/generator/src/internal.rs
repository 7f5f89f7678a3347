//! Internal motions generator (section 4.2.1): the reference cable configuration `N_ref`,
//! integrated from `W_ref = W_obs + W_hmn` (Eqs. 6-8, 29-30).
//!
//! Frames and units: every vector is in the WORLD frame, except the desired elevations
//! `P_eta_des` (and rates) and azimuths `P_alpha_des`, which are in the payload frame F_P
//! (Eq. 26). Angles in rad, rates in rad/s and rad/s^2, time in s. `n_dot = omega x n` (Eq. 6).
//!
//! One [`InternalMotions::step`] per cycle, for each cable `i`, at time `t_k`:
//! 1. `n_des = R P_n_des` and its world rates, which include the `omega x` terms of the
//!    rotating payload; world `eta_des`, `alpha_des` and their rates from [`polar_kinematics`].
//! 2. Eq. 30 with the CORRECTED elevation axis `n_xy = (n_y, -n_x, 0) / |.|` (paper-notes.md:
//!    the printed `P_xy` gives `(-n_y, n_x, 0)`, which lowers the cable for a positive rate),
//!    azimuth error wrapped to `[-pi, pi)`. `omega_hmn x n` then has polar rates exactly
//!    `(eta_dot_des + k_eta e_eta, alpha_dot_des + k_alpha e_alpha)`: both errors decay as
//!    `exp(-k t)` without obstacles.
//! 3. After a start or reset `omega_obs` ramps in from zero at
//!    [`InternalParams::obstacle_ramp_acceleration`] until it meets Eq. 28's, then is Eq. 28's;
//!    `omega_obs_dot` by filtered differentiation: the backward difference of that
//!    through a first-order low-pass `tau y_dot + y = u` (backward Euler), `tau` =
//!    [`InternalParams::derivative_time_constant`] (0: raw difference). Zero on the first cycle.
//! 4. Eq. 29, then `n_dot`, `n_ddot` (Eqs. 6-7) at `t_k`; the state advances to `t_{k+1}` by
//!    the exact rotation with the midpoint rate `omega + omega_dot dt / 2` (second order,
//!    unit norm kept by construction).
//!
//! Choices beyond the printed text:
//! - Eq. 30 prints no azimuth feedforward, although `alpha_des` moves in F_W when the payload
//!   rotates (its rate is computed in the text before Eq. 30): with
//!   [`InternalParams::azimuth_feedforward`] (default) `alpha_dot_des` is added next to
//!   `k_alpha (alpha_des - alpha_ref)`; without it (the printed law) a payload yawing at `w`
//!   is followed with the steady lag `w / k_alpha`.
//! - `omega_dot_hmn` is always the exact time derivative of `omega_hmn` (the printed one
//!   drops `k_alpha alpha_dot_des`, exact only for a world-fixed `alpha_des`), so that
//!   `n_ddot` and the anchor accelerations are consistent with `n_dot`.
//! - The feedback terms of Eq. 30 together turn the cable at no more than
//!   [`InternalParams::restore_rate_max`] (`c (k_eta e_eta, k_alpha e_alpha)` with `c <= 1`;
//!   `c = 1` as printed): a cable an obstacle let go of far from `N_des` returns at a bounded
//!   rate. `omega_dot` includes `c`'s own rate, so it stays exact but for a step where `c`
//!   reaches 1.
//! - Singular (near-vertical) cables: the azimuth and `n_xy` are undefined when `n_ref` or
//!   `n_des` is within [`InternalParams::vertical_angle`] of the vertical. There the law
//!   switches to geodesic tracking `omega_hmn = n_des x n_des_dot + k_eta (n_ref x n_des)`
//!   (feedforward of the rotation of `n_des` plus a turn toward it, defined everywhere), and
//!   [`CableReferences::geodesic`] flags the cable. `omega` is continuous in each mode, not
//!   across the switch.

use crate::formation::Formation;
use acts_model::{
    MAX_CABLES, ParamError, PayloadMotion, PerCable, angle_rates, angles_from_direction,
    integrate_unit_vector, polar_kinematics, wrap_angle,
};
use acts_shm_types::GeneratorDiagnostics;
use nalgebra::{Matrix3, Vector3};
use std::fmt;

const ZERO3: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);
const E3: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// Gains and timing of the generator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalParams {
    /// Elevation gain `k_eta` of Eq. 30 (1/s), also the gain of the geodesic fallback.
    pub k_eta: f64,
    /// Azimuth gain `k_alpha` of Eq. 30 (1/s).
    pub k_alpha: f64,
    /// Cycle time (s).
    pub dt: f64,
    /// Time constant of the low-pass on the differentiated `omega_obs` (s), `>= 0`.
    pub derivative_time_constant: f64,
    /// Angle from the vertical (rad) below which a cable uses the geodesic fallback.
    pub vertical_angle: f64,
    /// Add the world azimuth rate `alpha_dot_des` to Eq. 30 (see the module doc).
    pub azimuth_feedforward: bool,
    /// After a start or a reset, each cable's obstacle rate `omega_obs,i` ramps in from
    /// zero at this rate (rad/s^2) until it has caught up with Eq. 28's, then follows it.
    /// A start near an obstacle would otherwise ask the resting UAV for a velocity step (a
    /// 12-cable formation 0.36 m from columns: a cable slack, then 44-166 N).
    pub obstacle_ramp_acceleration: f64,
    /// Bound (rad/s) on the angular speed of the cable from Eq. 30's feedback terms, `k_eta
    /// e_eta` and `k_alpha e_alpha` together (the feedforward of `N_des`'s own motion is not
    /// bounded); `inf`: Eq. 30 as printed. Where an obstacle held a cable far from `N_des`,
    /// the printed law sends it back at `k e`, growing with how far: 60 deg off, 2 rad/s of
    /// azimuth, faster than a UAV holding ~1 N of tension can follow.
    pub restore_rate_max: f64,
}

impl Default for InternalParams {
    /// `k_eta = k_alpha = 2 /s` (errors decay with a 0.5 s time constant, well below the
    /// UAVs' tracking bandwidth), `dt = 1 ms` (1 kHz cycle), `tau = 20 ms` (20 cycles of
    /// smoothing on the obstacle rate, 8 Hz cut-off), vertical band 1 deg, feedforward on.
    fn default() -> Self {
        Self {
            k_eta: 2.0,
            k_alpha: 2.0,
            dt: 1e-3,
            derivative_time_constant: 0.02,
            vertical_angle: 1f64.to_radians(),
            azimuth_feedforward: true,
            obstacle_ramp_acceleration: 0.3,
            restore_rate_max: f64::INFINITY,
        }
    }
}

impl InternalParams {
    /// Checks every field; the error names the first invalid one.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = |field, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ParamError::new(field, v))
            }
        };
        positive("k_eta", self.k_eta)?;
        positive("k_alpha", self.k_alpha)?;
        positive("dt", self.dt)?;
        if self.restore_rate_max.is_nan() || self.restore_rate_max <= 0.0 {
            return Err(ParamError::new("restore_rate_max", self.restore_rate_max));
        }
        let tau = self.derivative_time_constant;
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(ParamError::new("derivative_time_constant", tau));
        }
        // Lower bound keeps sin(angle) above acts_model's VERTICAL_EPS.
        let va = self.vertical_angle;
        if !(1e-6..=std::f64::consts::FRAC_PI_4).contains(&va) {
            return Err(ParamError::new("vertical_angle", va));
        }
        positive(
            "obstacle_ramp_acceleration",
            self.obstacle_ramp_acceleration,
        )?;
        Ok(())
    }
}

/// Desired elevation of one cable in F_P, from the elevation shaping filter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ElevationSetpoint {
    /// `P_eta_des` (rad).
    pub eta: f64,
    /// `P_eta_dot_des` (rad/s).
    pub eta_dot: f64,
    /// `P_eta_ddot_des` (rad/s^2).
    pub eta_ddot: f64,
}

/// Inputs of one cycle. Slices have the generator's `m` entries.
#[derive(Debug, Clone, Copy)]
pub struct InternalInputs<'a> {
    /// Payload reference at this cycle: `R`, `omega = twist[3..6]`, `omega_dot = accel[3..6]`
    /// (world). The position and linear terms are not used.
    pub payload: &'a PayloadMotion,
    /// Desired elevations in F_P.
    pub elevation: &'a [ElevationSetpoint],
    /// Obstacle angular velocities `omega_obs,i` (world, Eq. 28).
    pub omega_obs: &'a [Vector3<f64>],
}

/// The cable references of one cycle, all at the same time `t_k`; `m` active entries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableReferences {
    /// Number of active cables.
    pub m: usize,
    /// `n_ref,i` (unit, world).
    pub n: PerCable<Vector3<f64>>,
    /// `n_dot_ref,i = omega_i x n_i` (Eq. 6).
    pub n_dot: PerCable<Vector3<f64>>,
    /// `n_ddot_ref,i = omega_dot_i x n_i + omega_i x n_dot_i` (Eq. 7).
    pub n_ddot: PerCable<Vector3<f64>>,
    /// `omega_i = omega_obs,i + omega_hmn,i` (Eq. 29).
    pub omega: PerCable<Vector3<f64>>,
    /// `omega_dot_i = omega_dot_obs,i + omega_dot_hmn,i` (Eq. 29).
    pub omega_dot: PerCable<Vector3<f64>>,
    /// The filtered derivative of `omega_obs,i`.
    pub omega_obs_dot: PerCable<Vector3<f64>>,
    /// World elevation of `n_ref,i` (rad).
    pub eta_ref: PerCable<f64>,
    /// World azimuth of `n_ref,i` (rad; 0 for an exactly vertical cable).
    pub alpha_ref: PerCable<f64>,
    /// World elevation of `n_des,i = R P_n_des,i` (rad).
    pub eta_des: PerCable<f64>,
    /// World azimuth of `n_des,i` (rad).
    pub alpha_des: PerCable<f64>,
    /// The cable used the geodesic fallback (near-vertical `n_ref` or `n_des`).
    pub geodesic: PerCable<bool>,
}

impl CableReferences {
    fn zeroed(m: usize) -> Self {
        Self {
            m,
            n: [ZERO3; MAX_CABLES],
            n_dot: [ZERO3; MAX_CABLES],
            n_ddot: [ZERO3; MAX_CABLES],
            omega: [ZERO3; MAX_CABLES],
            omega_dot: [ZERO3; MAX_CABLES],
            omega_obs_dot: [ZERO3; MAX_CABLES],
            eta_ref: [0.0; MAX_CABLES],
            alpha_ref: [0.0; MAX_CABLES],
            eta_des: [0.0; MAX_CABLES],
            alpha_des: [0.0; MAX_CABLES],
            geodesic: [false; MAX_CABLES],
        }
    }

    /// Writes the world elevations and azimuths (des and ref) into the generator
    /// diagnostics; entries past `m` are zeroed.
    pub fn write_diagnostics(&self, diag: &mut GeneratorDiagnostics) {
        let m = self.m.min(diag.elevation_des.len());
        for i in 0..diag.elevation_des.len() {
            let pick = |v: &PerCable<f64>| if i < m { v[i] } else { 0.0 };
            diag.elevation_des[i] = pick(&self.eta_des);
            diag.elevation_ref[i] = pick(&self.eta_ref);
            diag.azimuth_des[i] = pick(&self.alpha_des);
            diag.azimuth_ref[i] = pick(&self.alpha_ref);
        }
    }
}

/// Bad construction argument or per-cycle input. The generator is unchanged on error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InternalError {
    /// Invalid [`InternalParams`] field.
    Param(ParamError),
    /// More cables than [`MAX_CABLES`].
    TooManyCables {
        /// Requested count.
        m: usize,
    },
    /// A per-cable slice does not have `m` entries.
    LengthMismatch {
        /// Name of the input.
        what: &'static str,
        /// The generator's `m`.
        expected: usize,
        /// Its length.
        found: usize,
    },
    /// A NaN or infinite input (`index` is the cable, 0 for payload terms).
    NonFinite {
        /// Name of the input.
        what: &'static str,
        /// Cable index.
        index: usize,
    },
    /// A zero or non-finite initial direction.
    BadDirection {
        /// Cable index.
        index: usize,
    },
}

impl fmt::Display for InternalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Param(e) => write!(f, "internal motions: {e}"),
            Self::TooManyCables { m } => {
                write!(f, "internal motions: {m} cables exceed {MAX_CABLES}")
            }
            Self::LengthMismatch {
                what,
                expected,
                found,
            } => write!(
                f,
                "internal motions: `{what}` has {found} entries, expected {expected}"
            ),
            Self::NonFinite { what, index } => {
                write!(f, "internal motions: non-finite `{what}` (cable {index})")
            }
            Self::BadDirection { index } => {
                write!(
                    f,
                    "internal motions: direction {index} is zero or not finite"
                )
            }
        }
    }
}

impl std::error::Error for InternalError {}

impl From<ParamError> for InternalError {
    fn from(e: ParamError) -> Self {
        Self::Param(e)
    }
}

/// The internal motions generator: state `N_ref` and the obstacle-rate differentiator.
/// Fixed-size (`Copy`): no heap memory, no allocation per step.
#[derive(Debug, Clone, Copy)]
pub struct InternalMotions {
    params: InternalParams,
    m: usize,
    /// Constant desired azimuths `P_alpha_des,i` in F_P.
    p_alpha_des: PerCable<f64>,
    /// `N_ref` at the next cycle.
    n_ref: PerCable<Vector3<f64>>,
    omega_obs_prev: PerCable<Vector3<f64>>,
    omega_obs_dot: PerCable<Vector3<f64>>,
    has_prev: bool,
    /// Cable i's obstacle rate has caught up with Eq. 28's since the start or last reset.
    obs_caught_up: PerCable<bool>,
    out: CableReferences,
}

/// Desired direction in the world frame with its first two time derivatives.
struct DesiredDirection {
    n: Vector3<f64>,
    n_dot: Vector3<f64>,
    n_ddot: Vector3<f64>,
}

impl InternalMotions {
    /// Generator with `N_ref = N_des = R P_n_des` (Eq. 26) for the payload rotation `r`.
    /// `p_alpha_des` and `p_eta_des` are the F_P azimuths and initial elevations (rad).
    pub fn new(
        params: InternalParams,
        p_alpha_des: &[f64],
        p_eta_des: &[f64],
        r: &Matrix3<f64>,
    ) -> Result<Self, InternalError> {
        params.validate()?;
        let m = p_alpha_des.len();
        if m > MAX_CABLES {
            return Err(InternalError::TooManyCables { m });
        }
        check_len("p_eta_des", m, p_eta_des.len())?;
        if r.iter().any(|v| !v.is_finite()) {
            return Err(InternalError::NonFinite {
                what: "r",
                index: 0,
            });
        }
        let mut alpha = [0.0; MAX_CABLES];
        let mut n = [ZERO3; MAX_CABLES];
        for i in 0..m {
            if !(p_alpha_des[i].is_finite() && p_eta_des[i].is_finite()) {
                return Err(InternalError::NonFinite {
                    what: "p_angles_des",
                    index: i,
                });
            }
            alpha[i] = p_alpha_des[i];
            n[i] = (r * acts_model::direction_from_angles(p_eta_des[i], p_alpha_des[i]))
                .try_normalize(0.0)
                .ok_or(InternalError::BadDirection { index: i })?;
        }
        let mut g = Self {
            params,
            m,
            p_alpha_des: alpha,
            n_ref: [ZERO3; MAX_CABLES],
            omega_obs_prev: [ZERO3; MAX_CABLES],
            omega_obs_dot: [ZERO3; MAX_CABLES],
            has_prev: false,
            obs_caught_up: [false; MAX_CABLES],
            out: CableReferences::zeroed(m),
        };
        g.reset(&n[..m])?;
        Ok(g)
    }

    /// Generator for the formation's `P_alpha_des`, `P_eta_des` (section 4.1.1).
    pub fn from_formation(
        params: InternalParams,
        formation: &Formation,
        r: &Matrix3<f64>,
    ) -> Result<Self, InternalError> {
        let m = formation.m.min(MAX_CABLES);
        Self::new(
            params,
            &formation.azimuth[..m],
            &formation.elevation[..m],
            r,
        )
    }

    /// Goes on from the directions `n_ref` (normalised) with the obstacle rates as they
    /// were: a rejoin while the obstacles act (the vehicles held for a moment) must not
    /// start their ramp again from zero, which leaves a cable in a passage without its
    /// avoidance for as long as the ramp takes. Unchanged on error.
    pub fn redirect(&mut self, n_ref: &[Vector3<f64>]) -> Result<(), InternalError> {
        let (prev, dot, has, caught) = (
            self.omega_obs_prev,
            self.omega_obs_dot,
            self.has_prev,
            self.obs_caught_up,
        );
        self.reset(n_ref)?;
        self.omega_obs_prev = prev;
        self.omega_obs_dot = dot;
        self.has_prev = has;
        self.obs_caught_up = caught;
        Ok(())
    }

    /// Restarts from the directions `n_ref` (normalised), zero rates, and clears the
    /// obstacle-rate differentiator. Unchanged on error.
    pub fn reset(&mut self, n_ref: &[Vector3<f64>]) -> Result<(), InternalError> {
        check_len("n_ref", self.m, n_ref.len())?;
        let mut n = [ZERO3; MAX_CABLES];
        for (i, ni) in n_ref.iter().enumerate() {
            n[i] = ni
                .try_normalize(0.0)
                .filter(|v| v.iter().all(|c| c.is_finite()))
                .ok_or(InternalError::BadDirection { index: i })?;
        }
        self.n_ref = n;
        self.omega_obs_prev = [ZERO3; MAX_CABLES];
        self.omega_obs_dot = [ZERO3; MAX_CABLES];
        self.has_prev = false;
        self.obs_caught_up = [false; MAX_CABLES];
        let mut out = CableReferences::zeroed(self.m);
        out.n = n;
        for i in 0..self.m {
            let (eta, alpha) = angles_from_direction(&n[i]);
            out.eta_ref[i] = eta;
            out.alpha_ref[i] = alpha;
        }
        self.out = out;
        Ok(())
    }

    /// Number of cables.
    pub fn m(&self) -> usize {
        self.m
    }

    /// Parameters.
    pub fn params(&self) -> &InternalParams {
        &self.params
    }

    /// Desired azimuths `P_alpha_des` in F_P (rad).
    pub fn azimuths(&self) -> &[f64] {
        &self.p_alpha_des[..self.m]
    }

    /// `N_ref` at the next cycle (after the last [`Self::step`]).
    pub fn n_ref(&self) -> &[Vector3<f64>] {
        &self.n_ref[..self.m]
    }

    /// References of the last cycle (after [`Self::new`]/[`Self::reset`]: `N_ref` at rest).
    pub fn output(&self) -> &CableReferences {
        &self.out
    }

    /// One cycle at `t_k`: references at `t_k` from the current `N_ref`, then `N_ref`
    /// advances to `t_k + dt`. No allocation; the state is unchanged on error.
    pub fn step(&mut self, inputs: &InternalInputs<'_>) -> Result<&CableReferences, InternalError> {
        let m = self.m;
        check_len("elevation", m, inputs.elevation.len())?;
        check_len("omega_obs", m, inputs.omega_obs.len())?;
        check_inputs(inputs)?;

        let pm = inputs.payload;
        let omega_p = pm.twist.fixed_rows::<3>(3).into_owned();
        let omega_p_dot = pm.accel.fixed_rows::<3>(3).into_owned();
        let prm = self.params;
        let dt = prm.dt;
        let h_min = prm.vertical_angle.sin();
        // Backward-Euler low-pass of the backward difference.
        let lp = dt / (prm.derivative_time_constant + dt);

        let mut out = CableReferences::zeroed(m);
        let mut n_next = [ZERO3; MAX_CABLES];
        let mut obs_dot = [ZERO3; MAX_CABLES];
        let mut w_shaped = [ZERO3; MAX_CABLES];
        let mut caught_up = self.obs_caught_up;
        for i in 0..m {
            // After a start or reset the obstacle rate ramps in from zero until it meets Eq.
            // 28's; from then on it is Eq. 28's (the potential itself is continuous).
            let w_obs = if self.obs_caught_up[i] {
                inputs.omega_obs[i]
            } else {
                // Zero after a start or reset.
                let prev = self.omega_obs_prev[i];
                let step = inputs.omega_obs[i] - prev;
                let reach = prm.obstacle_ramp_acceleration * dt;
                if step.norm() > reach {
                    prev + step * (reach / step.norm())
                } else {
                    caught_up[i] = true;
                    inputs.omega_obs[i]
                }
            };
            w_shaped[i] = w_obs;
            obs_dot[i] = if self.has_prev {
                let raw = (w_obs - self.omega_obs_prev[i]) / dt;
                self.omega_obs_dot[i] + (raw - self.omega_obs_dot[i]) * lp
            } else {
                ZERO3
            };

            let des = desired_direction(
                &pm.r,
                &omega_p,
                &omega_p_dot,
                &inputs.elevation[i],
                self.p_alpha_des[i],
            );
            let n = self.n_ref[i];
            let (eta_ref, alpha_ref) = angles_from_direction(&n);
            let (eta_des, alpha_des) = angles_from_direction(&des.n);
            let h_ref = n.x.hypot(n.y);
            let polar_des = if des.n.x.hypot(des.n.y) > h_min {
                polar_kinematics(&des.n, &des.n_dot, &des.n_ddot)
            } else {
                None
            };

            let (omega, omega_dot, geodesic) = match polar_des {
                Some(pd) if h_ref > h_min => {
                    // Eq. 30, corrected elevation axis (raises the cable for a positive rate),
                    // its feedback bounded (`restore_rate_max`).
                    let axis = Vector3::new(n.y, -n.x, 0.0) / h_ref;
                    let ff = if prm.azimuth_feedforward { 1.0 } else { 0.0 };
                    let e_alpha = wrap_angle(pd.azimuth - alpha_ref);
                    let fb = [prm.k_eta * (pd.elevation - eta_ref), prm.k_alpha * e_alpha];
                    // The feedback's angular speed: an azimuth rate turns the cable at h times it.
                    let speed = fb[0].hypot(h_ref * fb[1]);
                    let c = restore_scale(speed, prm.restore_rate_max);
                    let u_eta = pd.elevation_rate + c * fb[0];
                    let u_alpha = ff * pd.azimuth_rate + c * fb[1];
                    let omega = w_obs + axis * u_eta + E3 * u_alpha; // Eq. 29
                    let n_dot = omega.cross(&n); // Eq. 6
                    // h > h_min >= VERTICAL_EPS, so the rates exist.
                    let (eta_dot_ref, alpha_dot_ref) =
                        angle_rates(&n, &n_dot).unwrap_or((0.0, 0.0));
                    let h_dot = (n.x * n_dot.x + n.y * n_dot.y) / h_ref;
                    let axis_dot =
                        Vector3::new(n_dot.y, -n_dot.x, 0.0) / h_ref - axis * (h_dot / h_ref);
                    let fb_dot = [
                        prm.k_eta * (pd.elevation_rate - eta_dot_ref),
                        prm.k_alpha * (pd.azimuth_rate - alpha_dot_ref),
                    ];
                    // d/dt of c fb: c is 1 or restore_rate_max / speed.
                    let c_dot = if c < 1.0 {
                        let sp_dot = (fb[0] * fb_dot[0]
                            + h_ref * fb[1] * (h_ref * fb_dot[1] + h_dot * fb[1]))
                            / speed;
                        -c * sp_dot / speed
                    } else {
                        0.0
                    };
                    let u_eta_dot = pd.elevation_acc + c * fb_dot[0] + c_dot * fb[0];
                    let u_alpha_dot = ff * pd.azimuth_acc + c * fb_dot[1] + c_dot * fb[1];
                    let omega_dot =
                        obs_dot[i] + axis * u_eta_dot + axis_dot * u_eta + E3 * u_alpha_dot;
                    (omega, omega_dot, false)
                }
                _ => {
                    // Geodesic fallback near the vertical (module doc), its turn toward n_des
                    // bounded like Eq. 30's feedback.
                    let fb = n.cross(&des.n) * prm.k_eta;
                    let c = restore_scale(fb.norm(), prm.restore_rate_max);
                    let omega = w_obs + des.n.cross(&des.n_dot) + fb * c;
                    let n_dot = omega.cross(&n);
                    let fb_dot = (n_dot.cross(&des.n) + n.cross(&des.n_dot)) * prm.k_eta;
                    let c_dot = if c < 1.0 {
                        -c * fb.dot(&fb_dot) / fb.norm_squared()
                    } else {
                        0.0
                    };
                    let omega_dot = obs_dot[i] + des.n.cross(&des.n_ddot) + fb_dot * c + fb * c_dot;
                    (omega, omega_dot, true)
                }
            };
            let n_dot = omega.cross(&n); // Eq. 6
            let n_ddot = omega_dot.cross(&n) + omega.cross(&n_dot); // Eq. 7

            out.n[i] = n;
            out.n_dot[i] = n_dot;
            out.n_ddot[i] = n_ddot;
            out.omega[i] = omega;
            out.omega_dot[i] = omega_dot;
            out.omega_obs_dot[i] = obs_dot[i];
            out.eta_ref[i] = eta_ref;
            out.alpha_ref[i] = alpha_ref;
            out.eta_des[i] = eta_des;
            out.alpha_des[i] = alpha_des;
            out.geodesic[i] = geodesic;
            // Exact rotation with the midpoint rate: second order in dt.
            n_next[i] = integrate_unit_vector(&n, &(omega + omega_dot * (0.5 * dt)), dt)
                .filter(|v| v.iter().all(|c| c.is_finite()))
                .ok_or(InternalError::NonFinite {
                    what: "omega_ref",
                    index: i,
                })?;
        }

        self.n_ref = n_next;
        self.omega_obs_dot = obs_dot;
        self.omega_obs_prev = w_shaped;
        self.obs_caught_up = caught_up;
        self.has_prev = true;
        self.out = out;
        Ok(&self.out)
    }
}

/// `n_des = R P_n_des` and its world rates: `d/dt (R v) = omega x (R v) + R v_dot`.
/// The factor (<= 1) that bounds a feedback turning the cable at `speed` (rad/s) to `max`.
fn restore_scale(speed: f64, max: f64) -> f64 {
    if speed > max { max / speed } else { 1.0 }
}

fn desired_direction(
    r: &Matrix3<f64>,
    omega: &Vector3<f64>,
    omega_dot: &Vector3<f64>,
    sp: &ElevationSetpoint,
    p_alpha: f64,
) -> DesiredDirection {
    let (se, ce) = sp.eta.sin_cos();
    let (sa, ca) = p_alpha.sin_cos();
    let pn = Vector3::new(ce * ca, ce * sa, se); // Eq. 26
    let pn_eta = Vector3::new(-se * ca, -se * sa, ce); // d P_n / d eta
    let pn_dot = pn_eta * sp.eta_dot;
    let pn_ddot = pn_eta * sp.eta_ddot - pn * (sp.eta_dot * sp.eta_dot);
    let n = r * pn;
    let v = r * pn_dot;
    let n_dot = omega.cross(&n) + v;
    let n_ddot =
        omega_dot.cross(&n) + omega.cross(&omega.cross(&n)) + omega.cross(&v) * 2.0 + r * pn_ddot;
    DesiredDirection { n, n_dot, n_ddot }
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), InternalError> {
    if expected == found {
        Ok(())
    } else {
        Err(InternalError::LengthMismatch {
            what,
            expected,
            found,
        })
    }
}

fn check_inputs(inputs: &InternalInputs<'_>) -> Result<(), InternalError> {
    let pm = inputs.payload;
    let bad = |what| Err(InternalError::NonFinite { what, index: 0 });
    if pm.r.iter().any(|v| !v.is_finite()) {
        return bad("payload.r");
    }
    if pm.twist.iter().any(|v| !v.is_finite()) {
        return bad("payload.twist");
    }
    if pm.accel.iter().any(|v| !v.is_finite()) {
        return bad("payload.accel");
    }
    for (index, e) in inputs.elevation.iter().enumerate() {
        if !(e.eta.is_finite() && e.eta_dot.is_finite() && e.eta_ddot.is_finite()) {
            return Err(InternalError::NonFinite {
                what: "elevation",
                index,
            });
        }
    }
    for (index, w) in inputs.omega_obs.iter().enumerate() {
        if w.iter().any(|v| !v.is_finite()) {
            return Err(InternalError::NonFinite {
                what: "omega_obs",
                index,
            });
        }
    }
    Ok(())
}

/// Trajectories shared by the tests of this module and of `anchors`.
#[cfg(test)]
pub(crate) mod testkit {
    use super::ElevationSetpoint;
    use acts_model::{
        PayloadMotion, rotation_from_rpy, world_acceleration_from_rpy, world_rates_from_rpy_rates,
    };
    use nalgebra::{Matrix3, Vector3, Vector6};

    /// The default system of config/hover.toml: 8 cables of 2 m, azimuths every 45 deg,
    /// elevation 40 deg, attachments on a 0.28 m circle at z = +0.1 m in F_P.
    pub const M: usize = 8;
    pub const RHO: f64 = 2.0;

    pub fn azimuths() -> [f64; M] {
        std::array::from_fn(|i| (45.0 * i as f64).to_radians())
    }

    pub fn elevations() -> [f64; M] {
        [40f64.to_radians(); M]
    }

    pub fn attachments() -> [Vector3<f64>; M] {
        let a = azimuths();
        std::array::from_fn(|i| Vector3::new(0.28 * a[i].cos(), 0.28 * a[i].sin(), 0.1))
    }

    pub fn at_rest(r: Matrix3<f64>) -> PayloadMotion {
        PayloadMotion {
            p: Vector3::zeros(),
            r,
            twist: Vector6::zeros(),
            accel: Vector6::zeros(),
        }
    }

    /// A payload moving and rotating (roll, pitch oscillating, yaw drifting), from smooth
    /// roll-pitch-yaw with the model's exact rate maps.
    pub fn moving_payload(t: f64) -> PayloadMotion {
        let (w1, w2, w3) = (0.9, 0.6, 1.3);
        let v = Vector3::new(
            0.15 * (w1 * t).sin(),
            -0.1 * (w2 * t).sin(),
            0.4 * t + 0.2 * (w3 * t).sin(),
        );
        let vd = Vector3::new(
            0.15 * w1 * (w1 * t).cos(),
            -0.1 * w2 * (w2 * t).cos(),
            0.4 + 0.2 * w3 * (w3 * t).cos(),
        );
        let vdd = Vector3::new(
            -0.15 * w1 * w1 * (w1 * t).sin(),
            0.1 * w2 * w2 * (w2 * t).sin(),
            -0.2 * w3 * w3 * (w3 * t).sin(),
        );
        let omega = world_rates_from_rpy_rates(&v, &vd);
        let omega_dot = world_acceleration_from_rpy(&v, &vd, &vdd);
        let p = Vector3::new(
            0.3 * (0.7 * t).sin(),
            0.2 * (1.0 - (0.5 * t).cos()),
            1.5 + 0.1 * (1.1 * t).sin(),
        );
        let p_dot = Vector3::new(
            0.21 * (0.7 * t).cos(),
            0.1 * (0.5 * t).sin(),
            0.11 * (1.1 * t).cos(),
        );
        let p_ddot = Vector3::new(
            -0.147 * (0.7 * t).sin(),
            0.05 * (0.5 * t).cos(),
            -0.121 * (1.1 * t).sin(),
        );
        PayloadMotion {
            p,
            r: rotation_from_rpy(&v),
            twist: Vector6::new(p_dot.x, p_dot.y, p_dot.z, omega.x, omega.y, omega.z),
            accel: Vector6::new(
                p_ddot.x,
                p_ddot.y,
                p_ddot.z,
                omega_dot.x,
                omega_dot.y,
                omega_dot.z,
            ),
        }
    }

    /// Elevation reshaping `40 deg + 0.15 sin(0.8 t + phase_i)` in F_P, exact derivatives.
    pub fn breathing(t: f64) -> [ElevationSetpoint; M] {
        std::array::from_fn(|i| {
            let ph = 0.8 * t + 0.3 * i as f64;
            ElevationSetpoint {
                eta: 40f64.to_radians() + 0.15 * ph.sin(),
                eta_dot: 0.12 * ph.cos(),
                eta_ddot: -0.096 * ph.sin(),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::testkit::*;
    use super::*;
    use acts_model::{direction_from_angles, rotation_exp, rotation_from_rpy};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn gen_with(params: InternalParams, r: &Matrix3<f64>) -> InternalMotions {
        InternalMotions::new(params, &azimuths(), &elevations(), r).unwrap()
    }

    fn hold(eta: f64) -> [ElevationSetpoint; M] {
        [ElevationSetpoint {
            eta,
            eta_dot: 0.0,
            eta_ddot: 0.0,
        }; M]
    }

    /// Payload-frame (elevation, azimuth) of `n`.
    fn p_angles(r: &Matrix3<f64>, n: &Vector3<f64>) -> (f64, f64) {
        angles_from_direction(&(r.transpose() * n))
    }

    const NO_OBS: [Vector3<f64>; M] = [ZERO3; M];

    /// A rejoin of a running generator (the vehicles held for a moment) keeps the obstacle
    /// rates in force; only a start or a restart ramps them in again from zero.
    #[test]
    fn a_redirect_keeps_the_obstacle_rates_a_reset_ramps_them_again() {
        let r = Matrix3::identity();
        let mut g = gen_with(InternalParams::default(), &r);
        let pm = at_rest(r);
        let sp = hold(40f64.to_radians());
        let mut obs = NO_OBS;
        obs[0] = Vector3::new(0.0, 0.3, 0.0);
        let step = |g: &mut InternalMotions| {
            let inputs = InternalInputs {
                payload: &pm,
                elevation: &sp,
                omega_obs: &obs,
            };
            g.step(&inputs).unwrap();
            g.omega_obs_prev[0]
        };
        for _ in 0..2000 {
            step(&mut g);
        }
        assert_eq!(step(&mut g), obs[0], "caught up with Eq. 28");
        let n: Vec<Vector3<f64>> = g.n_ref().to_vec();
        g.redirect(&n).unwrap();
        assert_eq!(step(&mut g), obs[0], "a rejoin keeps it");
        g.reset(&n).unwrap();
        let w = step(&mut g);
        assert!(w.norm() < 0.01, "a restart ramps from zero: {w:?}");
    }

    #[test]
    fn an_obstacle_rate_at_a_start_ramps_in_then_follows_eq_28_exactly() {
        let r = Matrix3::identity();
        let params = InternalParams::default();
        let a = params.obstacle_ramp_acceleration;
        let mut g = gen_with(params, &r);
        let pm = at_rest(r);
        let sp = hold(40f64.to_radians());
        // Cable 0 starts near an obstacle: Eq. 28 asks for 0.3 rad/s at once.
        let mut obs = NO_OBS;
        obs[0] = Vector3::new(0.0, 0.3, 0.0);
        let dt = params.dt;
        let ramp = (0.3 / (a * dt)).ceil() as usize;
        let mut last = ZERO3;
        for k in 0..ramp + 200 {
            let inputs = InternalInputs {
                payload: &pm,
                elevation: &sp,
                omega_obs: &obs,
            };
            let out = *g.step(&inputs).unwrap();
            let w = g.omega_obs_prev[0];
            // Never faster than the ramp; the derivative the anchors see is bounded too.
            assert!((w - last).norm() <= a * dt + 1e-12, "cycle {k}");
            assert!(out.omega_obs_dot[0].norm() <= a + 1e-9, "cycle {k}");
            last = w;
        }
        // Caught up after 0.3 / a s: Eq. 28's from then on, at once, a change included.
        assert_eq!(g.omega_obs_prev[0], obs[0]);
        obs[0] = Vector3::new(0.0, 0.9, 0.0);
        let inputs = InternalInputs {
            payload: &pm,
            elevation: &sp,
            omega_obs: &obs,
        };
        g.step(&inputs).unwrap();
        assert_eq!(g.omega_obs_prev[0], obs[0]);
        // A reset (a rejoin) ramps in again.
        let n: Vec<Vector3<f64>> = g.n_ref()[..M].to_vec();
        g.reset(&n).unwrap();
        g.step(&inputs).unwrap();
        assert!((g.omega_obs_prev[0].norm() - a * dt).abs() < 1e-12);
        // Cables without an obstacle are not held back.
        assert_eq!(g.omega_obs_prev[1], ZERO3);
    }

    #[test]
    fn converges_to_n_des_exponentially_with_each_gain() {
        // Tilted payload at rest: world angles differ from F_P angles.
        let r = rotation_from_rpy(&Vector3::new(0.1, -0.15, 0.7));
        let params = InternalParams {
            k_eta: 2.0,
            k_alpha: 3.0,
            ..InternalParams::default()
        };
        let mut g = gen_with(params, &r);
        let pm = at_rest(r);
        let sp = hold(40f64.to_radians());
        let n_des: [Vector3<f64>; M] = std::array::from_fn(|i| g.n_ref()[i]);
        let start: Vec<Vector3<f64>> = n_des
            .iter()
            .map(|n| {
                let (e, a) = angles_from_direction(n);
                direction_from_angles(e + 0.2, a - 0.3)
            })
            .collect();
        g.reset(&start).unwrap();
        let inputs = InternalInputs {
            payload: &pm,
            elevation: &sp,
            omega_obs: &NO_OBS,
        };
        for k in 0..=6000 {
            let out = *g.step(&inputs).unwrap();
            if k == 1000 {
                // t = 1 s: errors 0.2 e^-2 and -0.3 e^-3.
                for i in 0..M {
                    assert!(!out.geodesic[i]);
                    let e_eta = out.eta_ref[i] - out.eta_des[i];
                    let e_alpha = wrap_angle(out.alpha_ref[i] - out.alpha_des[i]);
                    assert!(
                        (e_eta / (0.2 * (-2.0f64).exp()) - 1.0).abs() < 1e-5,
                        "{e_eta}"
                    );
                    assert!(
                        (e_alpha / (-0.3 * (-3.0f64).exp()) - 1.0).abs() < 1e-5,
                        "{e_alpha}"
                    );
                }
            }
        }
        for i in 0..M {
            // 0.2 e^-12 = 1.2e-6 rad after 6 s.
            let err = (g.n_ref()[i] - n_des[i]).norm();
            assert!(err < 1.5e-6 && err > 1e-7, "cable {i}: {err}");
        }
    }

    #[test]
    fn positive_elevation_rate_raises_every_uav_relative_to_payload() {
        let r = rotation_from_rpy(&Vector3::new(-0.2, 0.1, 1.0));
        let mut g = gen_with(InternalParams::default(), &r);
        let pm = at_rest(r);
        let eta0 = 40f64.to_radians();
        let rate = 0.3;
        let pz0: Vec<f64> = g.n_ref().iter().map(|n| (r.transpose() * n).z).collect();
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let sp = [ElevationSetpoint {
                eta: eta0 + rate * t,
                eta_dot: rate,
                eta_ddot: 0.0,
            }; M];
            let out = *g
                .step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &NO_OBS,
                })
                .unwrap();
            if k == 0 {
                for i in 0..M {
                    // d/dt P_n_z = eta_dot cos(eta) > 0 for every cable.
                    let pz_dot = (r.transpose() * out.n_dot[i]).z;
                    assert!((pz_dot - rate * eta0.cos()).abs() < 1e-12, "{pz_dot}");
                }
            }
        }
        for i in 0..M {
            let (pe, pa) = p_angles(&r, &g.n_ref()[i]);
            // Midpoint integration: O(dt^2) tracking residual, held by the P terms.
            assert!((pe - (eta0 + rate)).abs() < 1e-8, "cable {i}: {pe}");
            let drift = wrap_angle(pa - azimuths()[i]);
            assert!(drift.abs() < 1e-8, "cable {i}: azimuth drift {drift}");
            assert!((r.transpose() * g.n_ref()[i]).z > pz0[i] + 0.15);
        }
        // The corrected axis itself: n = x, positive rate -> omega along -y (raises).
        let mut g = InternalMotions::new(
            InternalParams::default(),
            &[0.0],
            &[0.0],
            &Matrix3::identity(),
        )
        .unwrap();
        let pm = at_rest(Matrix3::identity());
        let out = g
            .step(&InternalInputs {
                payload: &pm,
                elevation: &[ElevationSetpoint {
                    eta: 0.0,
                    eta_dot: 1.0,
                    eta_ddot: 0.0,
                }],
                omega_obs: &[ZERO3],
            })
            .unwrap();
        assert!((out.omega[0] - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
        assert!((out.n_dot[0] - Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn yawing_payload_carries_n_ref_and_the_printed_law_lags() {
        let w = 0.5;
        for feedforward in [true, false] {
            let params = InternalParams {
                azimuth_feedforward: feedforward,
                ..InternalParams::default()
            };
            let mut g = gen_with(params, &Matrix3::identity());
            let sp = hold(40f64.to_radians());
            let mut worst: f64 = 0.0;
            for k in 0..6000 {
                let t = k as f64 * 1e-3;
                let r = rotation_exp(&Vector3::new(0.0, 0.0, w * t));
                let mut pm = at_rest(r);
                pm.twist[5] = w;
                g.step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &NO_OBS,
                })
                .unwrap();
                let r_next = rotation_exp(&Vector3::new(0.0, 0.0, w * (t + 1e-3)));
                for i in 0..M {
                    let (pe, pa) = p_angles(&r_next, &g.n_ref()[i]);
                    assert!((pe - 40f64.to_radians()).abs() < 1e-12);
                    worst = worst.max(wrap_angle(pa - azimuths()[i]).abs());
                    if !feedforward && k == 5999 {
                        // Steady lag w / k_alpha = 0.25 rad behind the payload.
                        let lag = wrap_angle(pa - azimuths()[i]);
                        assert!((lag + w / params.k_alpha).abs() < 1e-4, "{lag}");
                    }
                }
            }
            if feedforward {
                assert!(worst < 1e-12, "F_P azimuth drift {worst}");
            }
        }
    }

    #[test]
    fn general_rotation_keeps_payload_frame_angles() {
        // Roll, pitch and yaw all moving with angular acceleration; start on N_des.
        let pm0 = moving_payload(0.0);
        let mut g = gen_with(InternalParams::default(), &pm0.r);
        let sp = hold(40f64.to_radians());
        let mut worst: f64 = 0.0;
        for k in 0..10_000 {
            let pm = moving_payload(k as f64 * 1e-3);
            g.step(&InternalInputs {
                payload: &pm,
                elevation: &sp,
                omega_obs: &NO_OBS,
            })
            .unwrap();
            let r_next = moving_payload((k + 1) as f64 * 1e-3).r;
            for i in 0..M {
                let (pe, pa) = p_angles(&r_next, &g.n_ref()[i]);
                worst = worst
                    .max((pe - 40f64.to_radians()).abs())
                    .max(wrap_angle(pa - azimuths()[i]).abs());
            }
        }
        // O(dt^2) residual of the midpoint step (4e-8 rad = 80 nm at the UAV), bounded by
        // the P terms instead of accumulating.
        assert!(worst < 1e-7, "F_P angle drift {worst}");
    }

    #[test]
    fn constant_obstacle_rate_gives_steady_offset_that_vanishes() {
        let mut g = gen_with(InternalParams::default(), &Matrix3::identity());
        let pm = at_rest(Matrix3::identity());
        let sp = hold(40f64.to_radians());
        let mut obs = NO_OBS;
        obs[0] = Vector3::new(0.0, -0.2, 0.0); // cable at azimuth 0: raise axis is -y
        obs[2] = Vector3::new(0.0, 0.0, 0.3); // cable at azimuth 90 deg: pure azimuth
        obs[5] = Vector3::new(0.1, 0.05, 0.15); // generic
        let mut out = *g.output();
        for _ in 0..8000 {
            out = *g
                .step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &obs,
                })
                .unwrap();
        }
        let k = 2.0;
        let d_eta = |o: &CableReferences, i: usize| o.eta_ref[i] - o.eta_des[i];
        let d_alpha = |o: &CableReferences, i: usize| wrap_angle(o.alpha_ref[i] - o.alpha_des[i]);
        assert!(
            (d_eta(&out, 0) - 0.2 / k).abs() < 1e-6,
            "{}",
            d_eta(&out, 0)
        );
        assert!(d_alpha(&out, 0).abs() < 1e-12);
        assert!(
            (d_alpha(&out, 2) - 0.3 / k).abs() < 1e-6,
            "{}",
            d_alpha(&out, 2)
        );
        assert!(d_eta(&out, 2).abs() < 1e-12);
        // Generic: eta offset = omega_obs . n_xy / k_eta,
        // alpha offset = (omega_obs_z - n_z omega_obs . n) / (h^2 k_alpha), at the steady n.
        let n = out.n[5];
        let h = n.x.hypot(n.y);
        let n_xy = Vector3::new(n.y, -n.x, 0.0) / h;
        assert!((d_eta(&out, 5) - obs[5].dot(&n_xy) / k).abs() < 1e-6);
        assert!((d_alpha(&out, 5) - (obs[5].z - n.z * obs[5].dot(&n)) / (h * h * k)).abs() < 1e-6);
        assert!(d_eta(&out, 5).abs() > 0.01 && d_alpha(&out, 5).abs() > 0.01);
        for i in 0..M {
            // Balanced: the cable is at rest and the filtered obstacle rate derivative is 0.
            assert!(out.n_dot[i].norm() < 1e-6);
            assert!(out.omega_obs_dot[i].norm() < 1e-12);
            if ![0, 2, 5].contains(&i) {
                assert!(d_eta(&out, i).abs() < 1e-12 && d_alpha(&out, i).abs() < 1e-12);
            }
        }
        for _ in 0..8000 {
            out = *g
                .step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &NO_OBS,
                })
                .unwrap();
        }
        for i in 0..M {
            // 0.15 e^-16 = 1.7e-8.
            assert!(
                d_eta(&out, i).abs() < 1e-7 && d_alpha(&out, i).abs() < 1e-7,
                "cable {i}"
            );
        }
    }

    #[test]
    fn obstacle_rate_derivative_filter() {
        let params = InternalParams::default();
        let tau = params.derivative_time_constant;
        let mut g = gen_with(params, &Matrix3::identity());
        let pm = at_rest(Matrix3::identity());
        let sp = hold(40f64.to_radians());
        // Ramp on cable 1: the filtered derivative settles on the slope.
        let slope = Vector3::new(0.4, -0.2, 0.1);
        let mut obs = NO_OBS;
        for k in 0..500 {
            obs[1] = slope * (k as f64 * 1e-3);
            g.step(&InternalInputs {
                payload: &pm,
                elevation: &sp,
                omega_obs: &obs,
            })
            .unwrap();
        }
        // First-order lag: residual slope e^-(0.5/0.02) = e^-25.
        assert!((g.output().omega_obs_dot[1] - slope).norm() < 1e-10);
        // Step of 0.1 rad/s: the peak is 0.1 / (tau + dt) and the derivative integrates to 0.1.
        let mut g = gen_with(params, &Matrix3::identity());
        obs = NO_OBS;
        let mut integral = ZERO3;
        let mut peak: f64 = 0.0;
        for k in 0..1000 {
            obs[3] = if k >= 10 {
                Vector3::new(0.0, 0.0, 0.1)
            } else {
                ZERO3
            };
            let out = g
                .step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &obs,
                })
                .unwrap();
            integral += out.omega_obs_dot[3] * 1e-3;
            peak = peak.max(out.omega_obs_dot[3].z);
        }
        assert!((peak - 0.1 / (tau + 1e-3)).abs() < 1e-12);
        assert!((integral - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-12);
    }

    #[test]
    fn omega_dot_is_the_derivative_of_omega() {
        // As printed, and with the feedback bounded below what the start asks (0.27 rad off
        // at 2 /s): the bound holds at first, then lets go.
        for restore_rate_max in [f64::INFINITY, 0.1] {
            omega_dot_matches_its_finite_difference(InternalParams {
                restore_rate_max,
                ..InternalParams::default()
            });
        }
    }

    fn omega_dot_matches_its_finite_difference(params: InternalParams) {
        // Perturbed start, moving payload, reshaping: central differences of omega_i.
        let pm0 = moving_payload(0.0);
        let mut g = gen_with(params, &pm0.r);
        let start: Vec<Vector3<f64>> = g
            .n_ref()
            .iter()
            .map(|n| rotation_exp(&Vector3::new(0.1, -0.2, 0.15)) * n)
            .collect();
        g.reset(&start).unwrap();
        let dt = 1e-3;
        let outs: Vec<CableReferences> = (0..3000)
            .map(|k| {
                let t = k as f64 * dt;
                *g.step(&InternalInputs {
                    payload: &moving_payload(t),
                    elevation: &breathing(t),
                    omega_obs: &NO_OBS,
                })
                .unwrap()
            })
            .collect();
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        let mut kinks = 0;
        for k in 1..outs.len() - 1 {
            for i in 0..M {
                let fd = (outs[k + 1].omega[i] - outs[k - 1].omega[i]) / (2.0 * dt);
                // The bound's kinks (c reaching 1) leave omega_dot a step: skip the difference
                // across one.
                if (outs[k + 1].omega_dot[i] - outs[k - 1].omega_dot[i]).norm() > 1e-2 {
                    kinks += 1;
                    continue;
                }
                worst = worst.max((fd - outs[k].omega_dot[i]).norm());
                scale = scale.max(outs[k].omega_dot[i].norm());
            }
        }
        assert!(scale > 0.3, "trajectory too tame: {scale}");
        assert!(worst < 3e-6, "omega_dot vs FD: {worst} ({params:?})");
        // A few switches a cable for the bound, none as printed.
        let bounded = params.restore_rate_max.is_finite();
        assert!(
            if bounded { kinks <= 4 * M } else { kinks == 0 },
            "{kinks} kinks"
        );
    }

    #[test]
    fn a_cable_far_from_n_des_returns_at_the_bound_then_exponentially() {
        // An obstacle has just let go of cable 0, 60 deg of azimuth from N_des: Eq. 30 as
        // printed sends it back at k_alpha e h = 2 x 1.05 x cos 40 = 1.6 rad/s; bounded, at
        // 0.15 rad/s (a UAV on a 2 m cable at 0.3 m/s) until within 0.15 / k of N_des.
        let r = Matrix3::identity();
        let pm = at_rest(r);
        let sp = hold(40f64.to_radians());
        let inputs = InternalInputs {
            payload: &pm,
            elevation: &sp,
            omega_obs: &NO_OBS,
        };
        let first_speed = |params: InternalParams| {
            let mut g = gen_with(params, &r);
            let mut start: Vec<Vector3<f64>> = g.n_ref().to_vec();
            let (e, a) = angles_from_direction(&start[0]);
            start[0] = direction_from_angles(e, a + 60f64.to_radians());
            g.reset(&start).unwrap();
            let speeds: Vec<f64> = (0..12_000)
                .map(|_| g.step(&inputs).unwrap().n_dot[0].norm())
                .collect();
            let (e, a) = angles_from_direction(&g.n_ref()[0]);
            let n_des = direction_from_angles(e, a);
            (speeds, g, n_des)
        };
        let (printed, _, _) = first_speed(InternalParams::default());
        assert!((printed[0] - 2.0 * 60f64.to_radians() * 40f64.to_radians().cos()).abs() < 1e-3);
        let bound = 0.15;
        let (bounded, g, _) = first_speed(InternalParams {
            restore_rate_max: bound,
            ..InternalParams::default()
        });
        assert!(
            bounded.iter().all(|&v| v <= bound + 1e-9),
            "{:?}",
            bounded.iter().cloned().fold(0.0, f64::max)
        );
        assert!((bounded[0] - bound).abs() < 1e-9, "{}", bounded[0]);
        // 1.05 rad of arc at 0.77 h... : back within 0.1 deg in 12 s, the other cables never moved.
        let out = g.output();
        let e_alpha = wrap_angle(out.alpha_ref[0] - out.alpha_des[0]);
        assert!(
            e_alpha.abs() < 0.1f64.to_radians(),
            "{}",
            e_alpha.to_degrees()
        );
        assert!(bounded[11_999] < 1e-3);
    }

    #[test]
    fn unit_norm_kept_over_100k_steps() {
        let mut g = gen_with(InternalParams::default(), &moving_payload(0.0).r);
        let mut worst: f64 = 0.0;
        for k in 0..100_000 {
            let t = k as f64 * 1e-3;
            let obs: [Vector3<f64>; M] = std::array::from_fn(|i| {
                let s = (0.7 * t + i as f64).sin();
                Vector3::new(0.2 * s, -0.1 * s, 0.05)
            });
            let out = *g
                .step(&InternalInputs {
                    payload: &moving_payload(t),
                    elevation: &breathing(t),
                    omega_obs: &obs,
                })
                .unwrap();
            for i in 0..M {
                assert!(!out.geodesic[i]);
                worst = worst.max((g.n_ref()[i].norm() - 1.0).abs());
            }
        }
        assert!(worst < 1e-12, "{worst}");
    }

    #[test]
    fn tracking_law_decouples_elevation_and_azimuth() {
        // Random states (seeded): the polar rates of n_dot_ref are exactly the commanded
        // eta_dot_des + k_eta e_eta and alpha_dot_des + k_alpha e_alpha (Eq. 30, corrected).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let params = InternalParams {
            k_eta: 1.7,
            k_alpha: 2.9,
            ..InternalParams::default()
        };
        for _ in 0..200 {
            let rpy = Vector3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-3.0..3.0),
            );
            let mut pm = at_rest(rotation_from_rpy(&rpy));
            for j in 3..6 {
                pm.twist[j] = rng.random_range(-1.0..1.0);
                pm.accel[j] = rng.random_range(-1.0..1.0);
            }
            let mut g = gen_with(params, &pm.r);
            let start: Vec<Vector3<f64>> = (0..M)
                .map(|_| {
                    direction_from_angles(rng.random_range(-0.3..1.3), rng.random_range(-3.1..3.1))
                })
                .collect();
            g.reset(&start).unwrap();
            let sp: [ElevationSetpoint; M] = std::array::from_fn(|_| ElevationSetpoint {
                eta: rng.random_range(0.2..0.9),
                eta_dot: rng.random_range(-0.5..0.5),
                eta_ddot: rng.random_range(-0.5..0.5),
            });
            let out = *g
                .step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &NO_OBS,
                })
                .unwrap();
            for i in 0..M {
                let des = desired_direction(
                    &pm.r,
                    &pm.twist.fixed_rows::<3>(3).into_owned(),
                    &pm.accel.fixed_rows::<3>(3).into_owned(),
                    &sp[i],
                    azimuths()[i],
                );
                let pd = polar_kinematics(&des.n, &des.n_dot, &des.n_ddot).unwrap();
                let (eta_dot, alpha_dot) = angle_rates(&out.n[i], &out.n_dot[i]).unwrap();
                let want_eta = pd.elevation_rate + params.k_eta * (pd.elevation - out.eta_ref[i]);
                let want_alpha =
                    pd.azimuth_rate + params.k_alpha * wrap_angle(pd.azimuth - out.alpha_ref[i]);
                assert!(
                    (eta_dot - want_eta).abs() < 1e-12,
                    "{eta_dot} {want_eta} {} {:?}",
                    out.geodesic[i],
                    out.n[i]
                );
                assert!((alpha_dot - want_alpha).abs() < 1e-12);
                assert!(wrap_angle(pd.azimuth - out.alpha_ref[i]) >= -std::f64::consts::PI);
            }
        }
    }

    #[test]
    fn vertical_cables_use_the_geodesic_fallback() {
        // Reference cable exactly vertical: no NaN, it is brought down onto N_des.
        let mut g = gen_with(InternalParams::default(), &Matrix3::identity());
        let n_des: Vec<Vector3<f64>> = g.n_ref().to_vec();
        let mut start = n_des.clone();
        start[0] = Vector3::z();
        g.reset(&start).unwrap();
        let pm = at_rest(Matrix3::identity());
        let sp = hold(40f64.to_radians());
        let inputs = InternalInputs {
            payload: &pm,
            elevation: &sp,
            omega_obs: &NO_OBS,
        };
        let first = *g.step(&inputs).unwrap();
        assert!(first.geodesic[0] && !first.geodesic[1]);
        // Turns toward the desired azimuth 0: n_dot along +x.
        assert!(first.n_dot[0].x > 0.5 && first.n_dot[0].y.abs() < 1e-12);
        let mut last = first;
        for _ in 0..6000 {
            last = *g.step(&inputs).unwrap();
        }
        assert!(!last.geodesic[0]);
        assert!((g.n_ref()[0] - n_des[0]).norm() < 1e-5);

        // Desired cable vertical in the world (payload pitched by -50 deg): stays put, finite.
        let r = rotation_exp(&Vector3::new(0.0, -50f64.to_radians(), 0.0));
        let mut g = gen_with(InternalParams::default(), &r);
        assert!((g.n_ref()[0] - Vector3::z()).norm() < 1e-12);
        let pm = at_rest(r);
        for _ in 0..100 {
            let out = *g
                .step(&InternalInputs {
                    payload: &pm,
                    elevation: &sp,
                    omega_obs: &NO_OBS,
                })
                .unwrap();
            assert!(out.geodesic[0] && out.omega[0].norm() < 1e-12);
        }
        assert!((g.n_ref()[0] - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn bad_params_and_inputs_are_named_errors() {
        let d = InternalParams::default();
        assert_eq!(d.validate(), Ok(()));
        let cases = [
            (InternalParams { k_eta: 0.0, ..d }, "k_eta"),
            (InternalParams { k_alpha: -1.0, ..d }, "k_alpha"),
            (InternalParams { dt: f64::NAN, ..d }, "dt"),
            (
                InternalParams {
                    derivative_time_constant: -0.1,
                    ..d
                },
                "derivative_time_constant",
            ),
            (
                InternalParams {
                    vertical_angle: 1.0,
                    ..d
                },
                "vertical_angle",
            ),
        ];
        for (p, field) in cases {
            match InternalMotions::new(p, &azimuths(), &elevations(), &Matrix3::identity()) {
                Err(InternalError::Param(e)) => assert_eq!(e.field, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(matches!(
            InternalMotions::new(d, &[0.0; 17], &[0.0; 17], &Matrix3::identity()),
            Err(InternalError::TooManyCables { m: 17 })
        ));
        let mut g = gen_with(d, &Matrix3::identity());
        let before = g.n_ref().to_vec();
        let pm = at_rest(Matrix3::identity());
        let sp = hold(0.7);
        let short = [ZERO3; 3];
        assert_eq!(
            g.step(&InternalInputs {
                payload: &pm,
                elevation: &sp,
                omega_obs: &short,
            })
            .unwrap_err(),
            InternalError::LengthMismatch {
                what: "omega_obs",
                expected: M,
                found: 3
            }
        );
        let mut obs = NO_OBS;
        obs[4].y = f64::NAN;
        assert_eq!(
            g.step(&InternalInputs {
                payload: &pm,
                elevation: &sp,
                omega_obs: &obs,
            })
            .unwrap_err(),
            InternalError::NonFinite {
                what: "omega_obs",
                index: 4
            }
        );
        assert_eq!(g.n_ref(), &before[..]);
        assert_eq!(
            g.reset(&[ZERO3; M]),
            Err(InternalError::BadDirection { index: 0 })
        );
    }

    #[test]
    fn state_is_fixed_size() {
        // Copy types own no heap memory: the step cannot grow or free buffers.
        fn copy<T: Copy>() {}
        copy::<InternalMotions>();
        copy::<CableReferences>();
        copy::<InternalInputs<'_>>();
    }
}
