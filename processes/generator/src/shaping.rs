//! Input shaping of Appendix A (Fig. 21, Eqs. 48-49): piecewise-continuous velocity-like
//! inputs become smooth, bounded references.
//!
//! Units follow the input: [`ReferenceShaper`] takes a 3-vector rate (the DIB's payload
//! velocity in m/s, world frame, or its roll-pitch-yaw rates in rad/s, converted to `omega` by
//! the generator) and returns the integrated reference `x` (m or rad), its rate `v` and
//! acceleration `a`. [`ElevationShaper`] takes one cable's elevation rate `P_eta_dot_hmn`
//! (rad/s, payload frame) and returns `P_eta_des` and its derivatives. Fixed sample time `T`,
//! forward Euler as the paper does: `x(k+1) = x(k) + T v(k)`, `v(k+1) = v(k) + T a(k)`. Each
//! `step` returns the state at `k` with the acceleration applied over `[k, k+1]`, then advances.
//!
//! Stages:
//! - [`DoubleLowPass`]: two first-order lags `tau` in series (exact discretisation, stable for
//!   any `T / tau`), giving `v_LP` and its derivative `a_LP`. Inputs are clipped to the
//!   velocity bound first (anti-windup: a held input beyond the bound cannot charge the filter
//!   and delay the stop after release). Non-finite inputs are treated as zero and reported.
//! - Eq. 48: `a = sat(a_LP + k_r (v_LP - v))` with `|a| <= A` and `|v| <= V` (vector norms,
//!   the direction kept); the velocity bound becomes the acceleration bound of Appendix A,
//!   `|a(k)| <= (-v.u + sqrt((v.u)^2 - |v|^2 + V^2)) / T`, `u` the unsaturated direction, which
//!   gives `|v(k+1)| <= V` exactly (a norm clamp removes the last rounding ulp).
//! - Jerk bound (not in the paper; off while `j_max` is infinite): before the saturation the
//!   acceleration moves at most `J T` from the last step's. At a step of the input `u` Eq. 48's
//!   own jerk starts at about `|u| / tau^2` (26 m/s^3 for 0.26 m/s at tau = 0.1 s): a DIB that
//!   blocks or lets go a push is such a step, and a light formation's cables cannot follow it.
//!   The velocity bound and the range keep precedence (a step there may still be sharp).
//! - Eq. 49 with the braking distance `eta_dot^2 / (2 eta_ddot_max)` (the printed denominators
//!   `eta_min`, `eta_max` are a misprint, and so are the limits in the printed conditions: the
//!   upward case must test against `eta_max`, the downward one against `eta_min`).
//!   Forward Euler brakes over a longer distance than the continuous `v^2 / (2 A)`, so the
//!   continuous switching curve alone overshoots by up to ~`v T`. The shaper therefore also
//!   keeps the next state inside the discrete braking envelope
//!   `v <= max(sqrt(2 A r) - T A / 2, min(r / T, T A))`, `r` the distance left to the limit after
//!   the next position update. `(v + T A / 2)^2 / (2 A)` is the exact invariant of forward Euler
//!   under full braking, so along the envelope the shaper brakes at exactly `-eta_ddot_max`
//!   (the bang-bang of Eq. 49, one sample earlier than the continuous curve) and the last step
//!   lands on the limit with `eta_dot = 0`. The printed bang-bang branch only acts on states
//!   already outside the envelope (after [`ElevationShaper::reset`] with a rate). A final clamp
//!   puts `eta_des` on the limit (and zeroes an outward rate) if rounding or such a state would
//!   cross it: the range holds exactly; a clamp larger than rounding is reported.
//!
//! [`ShaperParams::x_max`] gives Eq. 48's components a range the same way (the rotation's roll
//! and pitch, 5.1.2): a ranged component brakes along the envelope at up to `A / sqrt(2)`.
//!
//! No allocation; parameters validated at construction ([`ParamError`] names field and value).

use acts_model::ParamError;
use nalgebra::{SVector, Vector3};

/// Changes of the state below this (rad) count as rounding, not as a reported range clamp.
const CLAMP_REPORT: f64 = 1e-12;

/// `x` scaled so that its norm (as nalgebra computes it) is at most `bound`.
fn clamp_norm<const D: usize>(x: SVector<f64, D>, bound: f64) -> SVector<f64, D> {
    let n = x.norm();
    if n <= bound {
        return x;
    }
    let mut y = x * (bound / n);
    while y.norm() > bound {
        y *= 1.0 - f64::EPSILON;
    }
    y
}

/// Two first-order low-pass filters in series (Fig. 21), time constant `tau` each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleLowPass<const D: usize> {
    /// `1 - exp(-T / tau)`: exact step response of one lag over `T`.
    gain: f64,
    tau: f64,
    y1: SVector<f64, D>,
    y2: SVector<f64, D>,
}

impl<const D: usize> DoubleLowPass<D> {
    /// Filter with sample time `dt` and time constant `tau` (s), both finite and > 0.
    pub fn new(dt: f64, tau: f64) -> Result<Self, ParamError> {
        positive("dt", dt)?;
        positive("tau", tau)?;
        Ok(Self {
            gain: -(-dt / tau).exp_m1(),
            tau,
            y1: SVector::zeros(),
            y2: SVector::zeros(),
        })
    }

    /// Both stages at `value` (steady state).
    pub fn reset(&mut self, value: SVector<f64, D>) {
        self.y1 = value;
        self.y2 = value;
    }

    /// Advances one sample with input `u`; returns `(v_LP, a_LP)`.
    pub fn step(&mut self, u: &SVector<f64, D>) -> (SVector<f64, D>, SVector<f64, D>) {
        self.y1 += (u - self.y1) * self.gain;
        self.y2 += (self.y1 - self.y2) * self.gain;
        (self.y2, self.output_rate())
    }

    /// Current `v_LP`.
    pub fn output(&self) -> SVector<f64, D> {
        self.y2
    }

    /// Current `a_LP = d/dt v_LP = (y1 - y2) / tau`.
    pub fn output_rate(&self) -> SVector<f64, D> {
        (self.y1 - self.y2) / self.tau
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, value))
    }
}

/// `sat` of Eq. 48: `a_cmd` shortened (direction kept) to `|a| <= a_max` and to the Appendix A
/// bound `|a| <= (-v.u + sqrt((v.u)^2 - |v|^2 + V^2)) / T` that keeps `|v + T a| <= V`.
fn saturate(
    a_cmd: &Vector3<f64>,
    v: &Vector3<f64>,
    v_max: f64,
    a_max: f64,
    dt: f64,
) -> Vector3<f64> {
    let magnitude = a_cmd.norm();
    if magnitude == 0.0 || !magnitude.is_finite() {
        return Vector3::zeros();
    }
    let dir = a_cmd / magnitude;
    let b = v.dot(&dir);
    let slack = (v_max * v_max - v.norm_squared()).max(0.0);
    let root = (b * b + slack).sqrt();
    // (-b + root) / T, rationalised when b > 0 to avoid cancellation near |v| = V.
    let from_v = (if b > 0.0 {
        slack / (b + root)
    } else {
        root - b
    }) / dt;
    clamp_norm(dir * magnitude.min(from_v).min(a_max), a_max)
}

/// Parameters of the Eq. 48 tracker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaperParams {
    /// Sample time `T`, s (default 0.001: the 1 kHz cycle).
    pub dt: f64,
    /// Low-pass time constant of each stage, s (default 0.1).
    pub tau: f64,
    /// Tracking gain `k_r`, 1/s, with `k_r T <= 1` (default 5).
    pub k_r: f64,
    /// Velocity bound `V` (default 1.0 m/s translation, 0.3 rad/s rotation).
    pub v_max: f64,
    /// Acceleration bound `A` (default 0.5 m/s^2 translation, 0.3 rad/s^2 rotation).
    pub a_max: f64,
    /// Range of each component, `|x_k| <= x_max_k` (infinite: none). The rotation channel
    /// bounds roll and pitch (5.1.2: "a saturation on the maximum roll and pitch angles").
    pub x_max: Vector3<f64>,
    /// Jerk bound `J`: `|a(k) - a(k-1)| <= J T` (infinite: none, the paper's Eq. 48). The
    /// velocity bound and the range keep precedence over it.
    pub j_max: f64,
}

impl ShaperParams {
    /// Payload translation: V = 1 m/s, A = 0.5 m/s^2 (config `limits` defaults).
    pub fn translation() -> Self {
        Self {
            dt: 0.001,
            tau: 0.1,
            k_r: 5.0,
            v_max: 1.0,
            a_max: 0.5,
            x_max: Vector3::repeat(f64::INFINITY),
            j_max: f64::INFINITY,
        }
    }

    /// Payload roll-pitch-yaw rates: V = 0.3 rad/s, A = 0.3 rad/s^2.
    pub fn rotation() -> Self {
        Self {
            v_max: 0.3,
            a_max: 0.3,
            ..Self::translation()
        }
    }

    /// Checks every field; the error names the first bad one and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("dt", self.dt)?;
        positive("tau", self.tau)?;
        positive("k_r", self.k_r)?;
        // Forward Euler of v' = k_r (v_LP - v) overshoots for k_r T > 1.
        if self.k_r * self.dt > 1.0 {
            return Err(ParamError::new("k_r", self.k_r));
        }
        positive("v_max", self.v_max)?;
        positive("a_max", self.a_max)?;
        if self.j_max.is_nan() || self.j_max <= 0.0 {
            return Err(ParamError::new("j_max", self.j_max));
        }
        // Positive; infinite for no range.
        match self.x_max.iter().find(|x| x.is_nan() || **x <= 0.0) {
            Some(x) => Err(ParamError::new("x_max", *x)),
            None => Ok(()),
        }
    }
}

/// Largest rate at distance `r` from a limit from which forward Euler with sample time `t`
/// can stop with `|a| <= a_max` without crossing it (see the module doc).
fn braking_envelope(r: f64, a_max: f64, t: f64) -> f64 {
    if r <= 0.0 {
        return 0.0;
    }
    ((2.0 * a_max * r).sqrt() - 0.5 * t * a_max).max((r / t).min(t * a_max))
}

impl Default for ShaperParams {
    fn default() -> Self {
        Self::translation()
    }
}

/// Whether the input of a step was used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputStatus {
    /// Finite input (possibly clipped to the velocity bound).
    Ok,
    /// Non-finite input, replaced by zero (the reference brakes to rest).
    Rejected,
}

/// Output of [`ReferenceShaper::step`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapedReference {
    /// Integrated reference (position in m or roll-pitch-yaw in rad).
    pub x: Vector3<f64>,
    /// Its rate, `|v| <= V`.
    pub v: Vector3<f64>,
    /// Acceleration applied over `[k, k+1]`, `|a| <= A`.
    pub a: Vector3<f64>,
    /// Input handling of this step.
    pub input: InputStatus,
}

/// Eq. 48 tracker behind a [`DoubleLowPass`], on a 3-vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceShaper {
    params: ShaperParams,
    lp: DoubleLowPass<3>,
    x: Vector3<f64>,
    v: Vector3<f64>,
    /// The acceleration of the last step (what the jerk bound measures from).
    a: Vector3<f64>,
}

impl ReferenceShaper {
    /// Shaper at rest at `x0`.
    pub fn new(params: ShaperParams, x0: Vector3<f64>) -> Result<Self, ParamError> {
        params.validate()?;
        if let Some(bad) = x0.iter().find(|c| !c.is_finite()) {
            return Err(ParamError::new("x0", *bad));
        }
        Ok(Self {
            lp: DoubleLowPass::new(params.dt, params.tau)?,
            params,
            x: x0,
            v: Vector3::zeros(),
            a: Vector3::zeros(),
        })
    }

    /// Parameters in use.
    pub fn params(&self) -> &ShaperParams {
        &self.params
    }

    /// Restarts at `x` moving at `v` (the rate clamped to `V`; a non-finite `x` keeps the
    /// current one, a non-finite `v` restarts at rest). The low-pass starts in steady state at
    /// `v`, so the next steps continue the motion and then follow the input within `A`: a
    /// rejoin at the measured velocity brakes as the shaping would, with no velocity jump.
    pub fn reset(&mut self, x: Vector3<f64>, v: Vector3<f64>) {
        if x.iter().all(|c| c.is_finite()) {
            self.x = x;
        }
        self.v = if v.iter().all(|c| c.is_finite()) {
            clamp_norm(v, self.params.v_max)
        } else {
            Vector3::zeros()
        };
        self.lp.reset(self.v);
        self.a = Vector3::zeros();
    }

    /// Current reference `x`.
    pub fn position(&self) -> Vector3<f64> {
        self.x
    }

    /// Current reference rate `v`.
    pub fn velocity(&self) -> Vector3<f64> {
        self.v
    }

    /// One sample with input rate `u` (e.g. `p_dot_DIB`).
    pub fn step(&mut self, u: &Vector3<f64>) -> ShapedReference {
        let ShaperParams {
            dt,
            k_r,
            v_max,
            a_max,
            ..
        } = self.params;
        let (u, input) = if u.iter().all(|c| c.is_finite()) {
            (clamp_norm(*u, v_max), InputStatus::Ok)
        } else {
            (Vector3::zeros(), InputStatus::Rejected)
        };
        let (v_lp, a_lp) = self.lp.step(&u);
        let mut a_cmd = a_lp + (v_lp - self.v) * k_r; // Eq. 48, unsaturated
        if self.params.j_max.is_finite() {
            a_cmd = self.a + clamp_norm(a_cmd - self.a, self.params.j_max * dt);
        }
        let a = self.within_range(saturate(&a_cmd, &self.v, v_max, a_max, dt));
        self.a = a;
        let out = ShapedReference {
            x: self.x,
            v: self.v,
            a,
            input,
        };
        let inside = self.x.zip_map(&self.params.x_max, |x, m| x.abs() <= m);
        self.x += self.v * dt;
        self.v = clamp_norm(self.v + a * dt, v_max);
        // Rounding must not cross a limit the state was within.
        for k in 0..3 {
            let m = self.params.x_max[k];
            if inside[k] && self.x[k].abs() > m {
                self.x[k] = self.x[k].clamp(-m, m);
                if self.x[k] * self.v[k] > 0.0 {
                    self.v[k] = 0.0;
                }
            }
        }
        out
    }

    /// `a` with each ranged component braking along the discrete envelope of its limits
    /// (as Eq. 49 does for the elevation) at up to `A / sqrt(2)`, so that two braking
    /// components stay within `A`; the free components shortened to keep `|a| <= A`. A
    /// component outside its range (after a reset) only brakes its outward rate.
    fn within_range(&self, a: Vector3<f64>) -> Vector3<f64> {
        let ShaperParams {
            dt, a_max, x_max, ..
        } = self.params;
        let a_b = a_max * std::f64::consts::FRAC_1_SQRT_2;
        let mut out = a;
        let mut braking = [false; 3];
        for k in 0..3 {
            let m = x_max[k];
            if !m.is_finite() {
                continue;
            }
            let (x, v) = (self.x[k], self.v[k]);
            let next = x + v * dt;
            let hi = (braking_envelope(m - next, a_b, dt) - v) / dt;
            let lo = (-braking_envelope(next + m, a_b, dt) - v) / dt;
            let ak = if a[k] > hi {
                hi.max(-a_b)
            } else if a[k] < lo {
                lo.min(a_b)
            } else {
                continue;
            };
            out[k] = ak;
            braking[k] = true;
        }
        if braking.iter().any(|b| *b) {
            let used: f64 = (0..3)
                .filter(|&k| braking[k])
                .map(|k| out[k] * out[k])
                .sum();
            let free: f64 = (0..3)
                .filter(|&k| !braking[k])
                .map(|k| out[k] * out[k])
                .sum();
            let room = (a_max * a_max - used).max(0.0);
            if free > room {
                let scale = (room / free).sqrt();
                for k in (0..3).filter(|&k| !braking[k]) {
                    out[k] *= scale;
                }
            }
        }
        clamp_norm(out, a_max)
    }
}

/// Parameters of the Eq. 49 elevation channel (angles in the payload frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElevationParams {
    /// Sample time `T`, s (default 0.001).
    pub dt: f64,
    /// Low-pass time constant of each stage, s (default 0.1).
    pub tau: f64,
    /// Tracking gain `k_eta`, 1/s, with `k_eta T <= 1` (default 5).
    pub k_eta: f64,
    /// Lower elevation bound `eta_min`, rad, > 0 (default 25 deg).
    pub eta_min: f64,
    /// Upper elevation bound `eta_max`, rad, < pi/2 (default 70 deg).
    pub eta_max: f64,
    /// Rate bound `eta_dot_max`, rad/s (default 0.15).
    pub rate_max: f64,
    /// Acceleration bound `eta_ddot_max`, rad/s^2, with `eta_ddot_max T <= eta_dot_max`
    /// (default 0.3).
    pub accel_max: f64,
}

impl Default for ElevationParams {
    fn default() -> Self {
        Self {
            dt: 0.001,
            tau: 0.1,
            k_eta: 5.0,
            eta_min: 25f64.to_radians(),
            eta_max: 70f64.to_radians(),
            rate_max: 0.15,
            accel_max: 0.3,
        }
    }
}

impl ElevationParams {
    /// Checks every field; the error names the first bad one and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("dt", self.dt)?;
        positive("tau", self.tau)?;
        positive("k_eta", self.k_eta)?;
        if self.k_eta * self.dt > 1.0 {
            return Err(ParamError::new("k_eta", self.k_eta));
        }
        // Section 4.2.2: 0 < eta_min <= eta <= eta_max < pi/2 keeps singularities out.
        if !(self.eta_min > 0.0 && self.eta_min < core::f64::consts::FRAC_PI_2) {
            return Err(ParamError::new("eta_min", self.eta_min));
        }
        if !(self.eta_max > self.eta_min && self.eta_max < core::f64::consts::FRAC_PI_2) {
            return Err(ParamError::new("eta_max", self.eta_max));
        }
        positive("rate_max", self.rate_max)?;
        positive("accel_max", self.accel_max)?;
        // One braking step must not reverse past the rate bound.
        if self.accel_max * self.dt > self.rate_max {
            return Err(ParamError::new("accel_max", self.accel_max));
        }
        Ok(())
    }
}

/// Output of [`ElevationShaper::step`] at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapedElevation {
    /// `P_eta_des`, rad, within `[eta_min, eta_max]`.
    pub eta: f64,
    /// `P_eta_dot_des`, rad/s, `|.| <= eta_dot_max`.
    pub eta_dot: f64,
    /// `P_eta_ddot_des` over `[k, k+1]`, rad/s^2, `|.| <= eta_ddot_max`.
    pub eta_ddot: f64,
    /// Input handling of this step.
    pub input: InputStatus,
    /// True when the next state had to be clamped onto a limit by more than rounding (only
    /// from a state outside the braking envelope).
    pub clamped: bool,
}

/// Eq. 49 for one cable's elevation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElevationShaper {
    params: ElevationParams,
    lp: DoubleLowPass<1>,
    eta: f64,
    eta_dot: f64,
}

impl ElevationShaper {
    /// Shaper at rest at `eta0` (rad, within the range).
    pub fn new(params: ElevationParams, eta0: f64) -> Result<Self, ParamError> {
        params.validate()?;
        let mut s = Self {
            lp: DoubleLowPass::new(params.dt, params.tau)?,
            params,
            eta: eta0,
            eta_dot: 0.0,
        };
        s.reset(eta0, 0.0)
            .map_err(|e| ParamError::new("eta0", e.value))?;
        Ok(s)
    }

    /// Parameters in use.
    pub fn params(&self) -> &ElevationParams {
        &self.params
    }

    /// Restarts at `eta` (in range) moving at `eta_dot` (`|.| <= eta_dot_max`), the low-pass in
    /// steady state at `eta_dot`: a rejoin during a squeeze continues it instead of restarting
    /// the rate from zero.
    pub fn reset(&mut self, eta: f64, eta_dot: f64) -> Result<(), ParamError> {
        let p = &self.params;
        if !(eta >= p.eta_min && eta <= p.eta_max) {
            return Err(ParamError::new("eta", eta));
        }
        if eta_dot.is_nan() || eta_dot.abs() > p.rate_max {
            return Err(ParamError::new("eta_dot", eta_dot));
        }
        self.eta = eta;
        self.eta_dot = eta_dot;
        self.lp.reset(SVector::<f64, 1>::from_element(eta_dot));
        Ok(())
    }

    /// Current `eta_des`.
    pub fn elevation(&self) -> f64 {
        self.eta
    }

    /// Current `eta_dot_des`.
    pub fn rate(&self) -> f64 {
        self.eta_dot
    }

    /// Largest rate at distance `r` from a limit from which forward Euler can stop with
    /// `|eta_ddot| <= A` without crossing it (see the module doc).
    fn envelope(&self, r: f64) -> f64 {
        braking_envelope(r, self.params.accel_max, self.params.dt)
    }

    /// One sample with the operator's elevation rate `u` (`P_eta_dot_hmn`, rad/s).
    pub fn step(&mut self, u: f64) -> ShapedElevation {
        let ElevationParams {
            dt,
            k_eta,
            eta_min,
            eta_max,
            rate_max,
            accel_max,
            ..
        } = self.params;
        let (u, input) = if u.is_finite() {
            (u.clamp(-rate_max, rate_max), InputStatus::Ok)
        } else {
            (0.0, InputStatus::Rejected)
        };
        let (v_lp, a_lp) = self.lp.step(&SVector::<f64, 1>::new(u));
        let (x, v) = (self.eta, self.eta_dot);
        // Eq. 49, corrected braking distance and limits.
        let braking = v * v / (2.0 * accel_max);
        let mut a = if v > 0.0 && x >= eta_max - braking {
            -accel_max
        } else if v < 0.0 && x <= eta_min + braking {
            accel_max
        } else {
            let lo = (-accel_max).max((-rate_max - v) / dt);
            let hi = accel_max.min((rate_max - v) / dt);
            (a_lp[0] + k_eta * (v_lp[0] - v)).clamp(lo, hi)
        };
        let mut x_next = x + dt * v;
        let mut v_next = v + dt * a;
        // Discrete braking envelope at the state after this step.
        let v_up = self.envelope(eta_max - x_next);
        let v_down = -self.envelope(x_next - eta_min);
        if v_next > v_up {
            // Brake onto the envelope, or at -A if even that is not enough.
            let floor = v - dt * accel_max;
            (v_next, a) = if v_up > floor {
                (v_up, (v_up - v) / dt)
            } else {
                (floor, -accel_max)
            };
        } else if v_next < v_down {
            let ceiling = v + dt * accel_max;
            (v_next, a) = if v_down < ceiling {
                (v_down, (v_down - v) / dt)
            } else {
                (ceiling, accel_max)
            };
        }
        // Exact range: land on the limit, no outward rate there.
        let mut clamped = false;
        if x_next >= eta_max {
            clamped = x_next - eta_max > CLAMP_REPORT || v_next > CLAMP_REPORT;
            x_next = eta_max;
            v_next = v_next.min(0.0);
        } else if x_next <= eta_min {
            clamped = eta_min - x_next > CLAMP_REPORT || v_next < -CLAMP_REPORT;
            x_next = eta_min;
            v_next = v_next.max(0.0);
        }
        let out = ShapedElevation {
            eta: x,
            eta_dot: v,
            eta_ddot: a.clamp(-accel_max, accel_max),
            input,
            clamped,
        };
        self.eta = x_next;
        self.eta_dot = v_next;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A push let go and then blocked (the DIB's steps of the input): with the jerk bound the
    /// acceleration changes by at most J T a step and still stays within A, the reference
    /// reaches the push and then rest without overshooting either by more than 1 %; without
    /// it (the paper's Eq. 48) the same steps start at ~|u| / tau^2.
    #[test]
    fn the_jerk_bound_spreads_the_steps_of_a_push() {
        let u = Vector3::new(0.36, 0.0, 0.0);
        let run = |j_max: f64| {
            let p = ShaperParams {
                j_max,
                ..ShaperParams::translation()
            };
            let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
            let (mut last_a, mut jerk, mut v_hi, mut v_lo) =
                (Vector3::zeros(), 0.0f64, 0.0f64, 0.0f64);
            for k in 0..6000 {
                let input = if k < 3000 { u } else { Vector3::zeros() };
                let o = s.step(&input);
                assert!(o.a.norm() <= p.a_max + 1e-12, "|a| = {}", o.a.norm());
                jerk = jerk.max((o.a - last_a).norm() / p.dt);
                last_a = o.a;
                v_hi = v_hi.max(o.v.x);
                if k >= 3000 {
                    v_lo = v_lo.min(o.v.x);
                }
                if k == 2999 {
                    assert!(
                        (o.v.x - u.x).abs() < 1e-3,
                        "v {} after 3 s of the push",
                        o.v.x
                    );
                }
            }
            assert!(
                s.velocity().norm() < 1e-3,
                "v {} after 3 s at rest",
                s.velocity().norm()
            );
            (jerk, v_hi, v_lo)
        };
        let (jerk, v_hi, v_lo) = run(5.0);
        assert!(jerk <= 5.0 + 1e-9, "jerk {jerk}");
        assert!(v_hi <= 1.01 * u.x, "overshoot to {v_hi}");
        assert!(v_lo >= -0.01 * u.x, "backs up at {v_lo}");
        let (paper, ..) = run(f64::INFINITY);
        assert!(paper > 20.0, "Eq. 48 alone: jerk {paper}");
    }

    #[test]
    fn roll_and_pitch_stop_at_their_range_and_yaw_is_free() {
        let lim = 0.2;
        let p = ShaperParams {
            x_max: Vector3::new(lim, lim, f64::INFINITY),
            ..ShaperParams::rotation()
        };
        let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
        // Roll and pitch at full rate toward +, yaw too: 20 s, long past the limits.
        // |u| = 0.3 = V: not shortened.
        let u = Vector3::new(0.2, 0.2, 0.1);
        let mut peak: Vector3<f64> = Vector3::zeros();
        for _ in 0..20_000 {
            let o = s.step(&u);
            assert!(o.a.norm() <= p.a_max + 1e-12, "|a| = {}", o.a.norm());
            assert!(o.v.norm() <= p.v_max + 1e-12);
            peak = peak.zip_map(&o.x, |a: f64, b: f64| a.max(b));
        }
        assert!(peak.x <= lim && peak.y <= lim, "peak {peak:?}");
        // At rest on the limit, not short of it.
        assert!((s.position().x - lim).abs() < 1e-6 && (s.position().y - lim).abs() < 1e-6);
        assert!(s.velocity().x.abs() < 1e-9 && s.velocity().y.abs() < 1e-9);
        // Yaw kept following its command: 0.1 rad/s for most of 20 s.
        assert!(s.position().z > 1.5, "yaw {}", s.position().z);
        assert!((s.velocity().z - 0.1).abs() < 1e-3);
        // And away from the limit at once.
        let mut back = s;
        let o = (0..2000)
            .map(|_| back.step(&Vector3::new(-0.3, 0.0, 0.0)))
            .last()
            .unwrap();
        assert!(o.x.x < lim - 0.1, "roll {}", o.x.x);
    }

    #[test]
    fn a_reset_beyond_the_range_only_brakes_the_outward_rate() {
        let lim = 0.2;
        let p = ShaperParams {
            x_max: Vector3::new(lim, lim, f64::INFINITY),
            ..ShaperParams::rotation()
        };
        let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
        s.reset(Vector3::new(0.25, 0.0, 0.0), Vector3::new(0.1, 0.0, 0.0));
        let mut last = s.position().x;
        let mut peak = last;
        for _ in 0..3000 {
            let o = s.step(&Vector3::zeros());
            // No jump back into the range: continuous, braking at up to A.
            assert!((o.x.x - last).abs() <= 0.1 * p.dt + 1e-12);
            assert!(o.a.norm() <= p.a_max + 1e-12);
            last = o.x.x;
            peak = peak.max(o.x.x);
        }
        // 0.1 rad/s braked at A / sqrt(2): at most 0.1^2 / (2 * 0.212) = 0.024 rad further.
        assert!(peak < 0.25 + 0.03, "peak {peak}");
        assert!(
            s.velocity().x.abs() < 1e-6,
            "{:?} at {:?}",
            s.velocity(),
            s.position()
        );
    }

    use proptest::prelude::*;

    const T: f64 = 0.001;

    fn vec3(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    /// Runs `n` steps with input `u`, checking the bounds and forward Euler on every step.
    fn run(s: &mut ReferenceShaper, u: Vector3<f64>, n: usize) -> ShapedReference {
        let p = *s.params();
        let mut last = s.step(&u);
        for _ in 1..n {
            let out = s.step(&u);
            check_step(&p, &last, &out);
            last = out;
        }
        last
    }

    fn check_step(p: &ShaperParams, prev: &ShapedReference, out: &ShapedReference) {
        assert!(out.v.norm() <= p.v_max, "|v| = {} > V", out.v.norm());
        assert!(out.a.norm() <= p.a_max, "|a| = {} > A", out.a.norm());
        // Forward Euler: position exact, velocity up to the final rounding clamp.
        assert_eq!(out.x, prev.x + prev.v * p.dt);
        assert!((out.v - (prev.v + prev.a * p.dt)).norm() <= 1e-15);
        // C1 velocity: no jump larger than T A.
        assert!((out.v - prev.v).norm() <= p.a_max * p.dt * (1.0 + 1e-12));
    }

    #[test]
    fn shaping_low_pass_matches_two_lags() {
        let mut lp = DoubleLowPass::<1>::new(T, 0.1).unwrap();
        let u = SVector::<f64, 1>::new(1.0);
        let mut prev = 0.0;
        let mut max_rate_jump = 0.0f64;
        let mut prev_rate = 0.0;
        for k in 1..=300 {
            let (v, a) = lp.step(&u);
            // a_LP is the derivative of v_LP.
            assert!(((v[0] - prev) / T - a[0]).abs() < 0.06, "k {k}");
            max_rate_jump = max_rate_jump.max((a[0] - prev_rate).abs());
            prev = v[0];
            prev_rate = a[0];
        }
        // Continuous cascade: 1 - e^{-t/tau} (1 + t/tau) = 0.8009 at t = 3 tau.
        let exact = 1.0 - (-3f64).exp() * 4.0;
        assert!((prev - exact).abs() < 5e-3, "{prev} vs {exact}");
        // The step enters a_LP continuously: at most u (1 - e^{-T/tau}) / tau ~ 0.1 per step.
        assert!(max_rate_jump < 0.1, "{max_rate_jump}");
        assert!(DoubleLowPass::<3>::new(T, 0.0).is_err());
    }

    #[test]
    fn shaping_constant_input_converges_without_error() {
        for params in [ShaperParams::translation(), ShaperParams::rotation()] {
            let mut s = ReferenceShaper::new(params, vec3(1.0, 2.0, 4.0)).unwrap();
            let u = vec3(0.6, -0.3, 0.2) * (params.v_max / 0.8);
            assert!(u.norm() < params.v_max);
            let out = run(&mut s, u, 30_000);
            assert!((out.v - u).norm() < 1e-12, "{:?} vs {u:?}", out.v);
            assert!(out.a.norm() < 1e-12);
            let next = s.step(&u);
            assert!((next.x - out.x - u * T).norm() < 1e-14);
        }
    }

    #[test]
    fn shaping_step_and_reversal_stay_bounded_and_c1() {
        let p = ShaperParams::translation();
        let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
        // A step twice the velocity bound: clipped, v_ref rises at <= A and settles at V.
        let out = run(&mut s, vec3(2.0, 0.0, 0.0), 10_000);
        assert!((out.v.x - p.v_max).abs() < 1e-12 && out.v.y.abs() < 1e-15);
        // Reaching V from rest at A = 0.5 m/s^2 takes at least 2 s.
        let mut s2 = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
        let after_2s = run(&mut s2, vec3(2.0, 0.0, 0.0), 1_999);
        assert!(after_2s.v.x < p.v_max);
        // Reversal with a sideways component: the velocity turns without jumps.
        let mut prev = s.step(&vec3(-2.0, 0.5, 0.0));
        let mut peak_a = 0.0f64;
        for _ in 0..10_000 {
            let out = s.step(&vec3(-2.0, 0.5, 0.0));
            check_step(&p, &prev, &out);
            peak_a = peak_a.max(out.a.norm());
            prev = out;
        }
        // The reversal saturates the acceleration (|a| reaches A, and no more).
        assert!((peak_a - p.a_max).abs() < 1e-12, "{peak_a}");
        let dir = vec3(-2.0, 0.5, 0.0).normalize();
        assert!((prev.v - dir * p.v_max).norm() < 1e-9, "{:?}", prev.v);
    }

    #[test]
    fn shaping_velocity_bound_is_exact_at_the_boundary() {
        let big = 1e9; // acceleration bound out of the way
        // |v| = 0.8 along the command: a <= (-0.8 + sqrt(0.64 - 0.64 + 1)) / T = 200.
        let a = saturate(&vec3(1e6, 0.0, 0.0), &vec3(0.8, 0.0, 0.0), 1.0, big, T);
        assert!((a - vec3(200.0, 0.0, 0.0)).norm() < 1e-9);
        assert!(((vec3(0.8, 0.0, 0.0) + a * T).norm() - 1.0).abs() < 1e-15);
        // At |v| = V, a command perpendicular to v cannot act (the step would leave the ball).
        let v = vec3(1.0, 0.0, 0.0);
        assert_eq!(
            saturate(&vec3(0.0, 5.0, 0.0), &v, 1.0, big, T),
            Vector3::zeros()
        );
        // Along (-1, 1)/sqrt 2: the bound is sqrt 2 / T and v + T a = (0, 1) is on the sphere.
        let a = saturate(&vec3(-1e6, 1e6, 0.0), &v, 1.0, big, T);
        assert!((v + a * T - vec3(0.0, 1.0, 0.0)).norm() < 1e-12);
        // Braking straight back: a = 2 V / T reverses v exactly onto the sphere.
        let a = saturate(&vec3(-1e9, 0.0, 0.0), &v, 1.0, big, T);
        assert!((a.x + 2000.0).abs() < 1e-9);
        // The acceleration bound cuts first when it is smaller; the direction is kept.
        let a = saturate(&vec3(3.0, 4.0, 0.0), &Vector3::zeros(), 1.0, 0.5, T);
        assert!((a - vec3(0.3, 0.4, 0.0)).norm() < 1e-15);
        assert_eq!(
            saturate(&Vector3::zeros(), &v, 1.0, 0.5, T),
            Vector3::zeros()
        );
        // In the shaper: pushing at the bound never leaves the ball.
        let p = ShaperParams::translation();
        let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
        run(&mut s, vec3(0.0, 5.0, 0.0), 8_000);
        let out = run(&mut s, vec3(5.0, 0.0, 0.0), 8_000);
        assert!(out.v.norm() <= p.v_max && (out.v.x - p.v_max).abs() < 1e-9);
    }

    #[test]
    fn shaping_rejects_non_finite_input_as_zero() {
        let p = ShaperParams::rotation();
        let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
        run(&mut s, vec3(0.2, 0.0, 0.0), 5_000);
        let out = s.step(&vec3(f64::NAN, 0.0, 0.0));
        assert_eq!(out.input, InputStatus::Rejected);
        let out = run(&mut s, vec3(0.0, f64::INFINITY, 0.0), 20_000);
        assert_eq!(out.input, InputStatus::Rejected);
        assert!(out.v.norm() < 1e-9 && out.x.iter().all(|c| c.is_finite()));
        assert!(s.step(&vec3(1e300, -1e300, 0.0)).input == InputStatus::Ok);
    }

    #[test]
    fn shaping_params_are_validated() {
        let base = ShaperParams::translation();
        let err = |p: ShaperParams| ReferenceShaper::new(p, Vector3::zeros()).err().unwrap();
        assert_eq!(
            err(ShaperParams { dt: 0.0, ..base }),
            ParamError::new("dt", 0.0)
        );
        assert_eq!(err(ShaperParams { tau: -1.0, ..base }).field, "tau");
        assert_eq!(
            err(ShaperParams {
                k_r: 2000.0,
                ..base
            }),
            ParamError::new("k_r", 2000.0)
        );
        assert_eq!(
            err(ShaperParams {
                v_max: f64::NAN,
                ..base
            })
            .field,
            "v_max"
        );
        assert_eq!(err(ShaperParams { a_max: 0.0, ..base }).field, "a_max");
        assert_eq!(err(ShaperParams { j_max: 0.0, ..base }).field, "j_max");
        assert_eq!(
            err(ShaperParams {
                j_max: f64::NAN,
                ..base
            })
            .field,
            "j_max"
        );
        let e = ReferenceShaper::new(base, vec3(0.0, f64::INFINITY, 0.0))
            .err()
            .unwrap();
        assert_eq!(e.field, "x0");
        let ep = ElevationParams::default();
        let eerr = |p: ElevationParams| ElevationShaper::new(p, 0.8).err().unwrap();
        assert_eq!(
            eerr(ElevationParams { eta_min: 0.0, ..ep }),
            ParamError::new("eta_min", 0.0)
        );
        assert_eq!(
            eerr(ElevationParams { eta_max: 1.6, ..ep }),
            ParamError::new("eta_max", 1.6)
        );
        assert_eq!(
            eerr(ElevationParams { eta_max: 0.3, ..ep }).field,
            "eta_max"
        );
        assert_eq!(eerr(ElevationParams { k_eta: 1e4, ..ep }).field, "k_eta");
        assert_eq!(
            eerr(ElevationParams {
                rate_max: -0.1,
                ..ep
            })
            .field,
            "rate_max"
        );
        assert_eq!(
            eerr(ElevationParams {
                accel_max: 200.0,
                ..ep
            })
            .field,
            "accel_max"
        );
        assert_eq!(
            ElevationShaper::new(ep, 1.5).err().unwrap(),
            ParamError::new("eta0", 1.5)
        );
        let mut s = ElevationShaper::new(ep, 0.8).unwrap();
        assert_eq!(
            s.reset(0.8, 0.2).err().unwrap(),
            ParamError::new("eta_dot", 0.2)
        );
    }

    /// Runs `n` elevation steps, checking range, bounds and forward Euler on every step.
    fn run_eta(
        s: &mut ElevationShaper,
        u: f64,
        n: usize,
    ) -> (ShapedElevation, Vec<ShapedElevation>) {
        let p = *s.params();
        let mut trace = Vec::with_capacity(n);
        let mut last = s.step(u);
        trace.push(last);
        for _ in 1..n {
            let out = s.step(u);
            check_eta(&p, &last, &out);
            trace.push(out);
            last = out;
        }
        (last, trace)
    }

    fn check_eta(p: &ElevationParams, prev: &ShapedElevation, out: &ShapedElevation) {
        assert!(
            out.eta >= p.eta_min && out.eta <= p.eta_max,
            "eta {} out of range",
            out.eta
        );
        assert!(out.eta_dot.abs() <= p.rate_max, "eta_dot {}", out.eta_dot);
        assert!(
            out.eta_ddot.abs() <= p.accel_max,
            "eta_ddot {}",
            out.eta_ddot
        );
        let euler = prev.eta + p.dt * prev.eta_dot;
        let on_limit = out.eta == p.eta_min || out.eta == p.eta_max;
        assert!(out.eta == euler || (on_limit && (out.eta - euler).abs() < 1e-12));
        assert!((out.eta_dot - (prev.eta_dot + p.dt * prev.eta_ddot)).abs() < 1e-12);
        // From rest the braking envelope keeps every state viable: no clamp beyond rounding.
        assert!(!prev.clamped, "clamped at eta {}", prev.eta);
    }

    #[test]
    fn elevation_held_toward_eta_max_stops_there() {
        let p = ElevationParams::default();
        let mut s = ElevationShaper::new(p, 40f64.to_radians()).unwrap();
        // The paper's button rate, +0.1 rad/s, held for 20 s (the 30 deg take ~5.2 s).
        let (last, trace) = run_eta(&mut s, 0.1, 20_000);
        assert_eq!(last.eta, p.eta_max);
        assert_eq!(last.eta_dot, 0.0);
        assert_eq!(last.eta_ddot, 0.0);
        let peak = trace.iter().map(|o| o.eta).fold(f64::MIN, f64::max);
        assert!(peak <= p.eta_max);
        // Braking starts v^2 / (2 A) = 0.01 / 0.6 = 0.0167 rad before the limit, at -A.
        let k = trace
            .iter()
            .position(|o| o.eta_ddot < -0.99 * p.accel_max)
            .unwrap();
        let gap = p.eta_max - trace[k].eta;
        assert!(
            // one partial braking step onto the envelope precedes the full braking
            (trace[k].eta_dot - 0.1).abs() < T * p.accel_max,
            "{}",
            trace[k].eta_dot
        );
        assert!(
            (gap - 0.1f64.powi(2) / (2.0 * p.accel_max)).abs() < 3e-4,
            "gap {gap}"
        );
        // Full braking for ~v / A = 0.333 s, the rate decreasing monotonically to 0.
        let stop = trace.iter().position(|o| o.eta == p.eta_max).unwrap();
        assert!((stop - k) as f64 * T > 0.33 && ((stop - k) as f64 * T) < 0.34);
        for w in trace[k..=stop].windows(2) {
            assert!(w[1].eta_dot <= w[0].eta_dot);
        }
        let full = trace[k..stop - 2]
            .iter()
            .filter(|o| (o.eta_ddot + p.accel_max).abs() < 1e-9)
            .count();
        assert!(
            full as f64 > 0.99 * (stop - k - 2) as f64,
            "{full} of {}",
            stop - k
        );
        // And it stays there.
        for o in &trace[stop..] {
            assert_eq!((o.eta, o.eta_dot), (p.eta_max, 0.0));
        }
    }

    #[test]
    fn elevation_reversal_leaves_the_limit_and_stops_at_eta_min() {
        let p = ElevationParams::default();
        let mut s = ElevationShaper::new(p, p.eta_max).unwrap();
        // At the upper limit, pushing further does nothing.
        let (last, _) = run_eta(&mut s, 0.15, 2_000);
        assert_eq!((last.eta, last.eta_dot), (p.eta_max, 0.0));
        // Reverse: the rate reaches -0.15 and the elevation ends exactly at eta_min.
        let (last, trace) = run_eta(&mut s, -1e6, 30_000);
        let fastest = trace.iter().map(|o| o.eta_dot).fold(0.0, f64::min);
        assert!((fastest + p.rate_max).abs() < 1e-12, "{fastest}");
        assert_eq!((last.eta, last.eta_dot), (p.eta_min, 0.0));
        // Reversal half-way: up for 2 s, then down; continuous rate throughout.
        let mid = 0.5 * (p.eta_min + p.eta_max);
        s.reset(mid, 0.0).unwrap();
        let (up, _) = run_eta(&mut s, 0.1, 2_000);
        assert!(up.eta > mid + 0.1 && up.eta_dot > 0.09);
        let (down, trace) = run_eta(&mut s, -0.1, 4_000);
        assert!(down.eta_dot < -0.099 && down.eta < up.eta);
        assert!(trace.iter().all(|o| o.eta_ddot.abs() <= p.accel_max));
    }

    #[test]
    fn elevation_state_beyond_the_braking_curve_is_clamped_exactly() {
        let p = ElevationParams::default();
        let mut s = ElevationShaper::new(p, 1.0).unwrap();
        // 1 mrad from the limit at 0.15 rad/s: stopping takes 0.0375 rad. Eq. 49 brakes at
        // once, the range clamp lands on eta_max with zero rate.
        s.reset(p.eta_max - 0.001, p.rate_max).unwrap();
        let first = s.step(0.15);
        assert_eq!(first.eta_ddot, -p.accel_max);
        let mut clamped = first.clamped;
        let mut peak = first.eta;
        for _ in 0..3_000 {
            let o = s.step(0.15);
            clamped |= o.clamped;
            peak = peak.max(o.eta);
        }
        assert!(clamped && peak <= p.eta_max);
        assert_eq!((s.elevation(), s.rate()), (p.eta_max, 0.0));
        // Same at the lower limit.
        s.reset(p.eta_min + 0.001, -p.rate_max).unwrap();
        assert_eq!(s.step(-0.15).eta_ddot, p.accel_max);
        for _ in 0..3_000 {
            assert!(s.step(-0.15).eta >= p.eta_min);
        }
        assert_eq!((s.elevation(), s.rate()), (p.eta_min, 0.0));
    }

    #[test]
    fn elevation_rejects_non_finite_input_as_zero() {
        let p = ElevationParams::default();
        let mut s = ElevationShaper::new(p, 0.8).unwrap();
        run_eta(&mut s, 0.1, 3_000);
        assert!(s.rate() > 0.09);
        let (last, _) = run_eta(&mut s, f64::NAN, 5_000);
        assert_eq!(last.input, InputStatus::Rejected);
        assert!(last.eta_dot.abs() < 1e-9 && last.eta.is_finite());
        assert_eq!(s.step(f64::NEG_INFINITY).input, InputStatus::Rejected);
    }

    /// Piecewise-constant inputs: normal, steps beyond the bounds, huge, zero, non-finite.
    fn segment(scale: f64) -> impl Strategy<Value = (f64, usize)> {
        let value = prop_oneof![
            6 => -3.0 * scale..3.0 * scale,
            2 => prop_oneof![Just(1e300), Just(-1e300), Just(1e12), Just(-1e12)],
            1 => Just(0.0),
            1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY)],
        ];
        (value, 1usize..4_000)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        #[test]
        fn shaping_random_inputs_respect_bounds(
            segs in prop::collection::vec((segment(1.0), segment(1.0), segment(1.0)), 1..12),
            rotation in any::<bool>(),
        ) {
            let p = if rotation { ShaperParams::rotation() } else { ShaperParams::translation() };
            let mut s = ReferenceShaper::new(p, Vector3::zeros()).unwrap();
            let mut prev = s.step(&Vector3::zeros());
            for ((ux, nx), (uy, _), (uz, _)) in segs {
                for _ in 0..nx {
                    let out = s.step(&vec3(ux, uy, uz));
                    check_step(&p, &prev, &out);
                    prev = out;
                }
            }
        }

        #[test]
        fn elevation_random_inputs_stay_in_range(
            segs in prop::collection::vec(segment(0.2), 1..20),
            start in 0.0f64..1.0,
        ) {
            let p = ElevationParams::default();
            let eta0 = p.eta_min + start * (p.eta_max - p.eta_min);
            let mut s = ElevationShaper::new(p, eta0).unwrap();
            let mut prev = s.step(0.0);
            for (u, n) in segs {
                for _ in 0..n {
                    let out = s.step(u);
                    check_eta(&p, &prev, &out);
                    prev = out;
                }
            }
        }
    }
}
