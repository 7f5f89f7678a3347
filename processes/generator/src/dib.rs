//! Dynamic input boundary (DIB) of section 4.2.3, Eqs. 31-34.
//!
//! World frame, SI units. Inputs: the operator's payload velocity `p_dot_hmn` (m/s) and angular
//! velocity `omega_hmn` (rad/s, world frame), the obstacle reaction `p_dot_obs` (m/s, Eq. 27),
//! and the wrench matrices `A(N) = J_R(N)^T N` (Eq. 21, column i = `[n_i; b_i x n_i]`, first `m`
//! columns) of the reference configuration `N_ref` and of the desired one `N_des`. A cable pulls
//! the payload with `+t_i n_i`, `t_min <= t_i <= t_max`.
//!
//! Eq. 31 gives the command directions `d_trn`, `d_rot` (zero for a zero command). The
//! capability along `d` is one of two metrics ([`CapabilityMetric`]):
//!
//! - [`CapabilityMetric::ClosedForm`], Eq. 32 as printed: `f(d, N) = max(0, max_t d^T [I 0] A t)`
//!   over the box `t_min <= t <= t_max`. A linear function on a box peaks at a vertex, each
//!   tension at the bound matching the sign of its contribution:
//!   `f = max(0, sum_i (d.n_i > 0 ? t_max : t_min) d.n_i)` ([`max_force`]); `tau` likewise with
//!   the moment rows `b_i x n_i` ([`max_torque`]). ~30 ns at m = 8, no allocation. It ignores
//!   that the other five wrench components must stay balanced (the payload must still be held
//!   against gravity and must not tilt), so it overestimates what the cables can do.
//! - [`CapabilityMetric::BalancedLp`], the true capability: the largest cable force along `d`
//!   with the rest of the cable wrench held at gravity compensation `w_g`:
//!   `max s s.t. A t = w_g + s [d; 0], t_min <= t <= t_max` (rotation: `[0; d]`; with
//!   `task_dim = 3` only the force rows are balanced). The reported force is
//!   `max(0, d^T f_g + s)`: the quantity of Eq. 32 under extra constraints, hence never above
//!   it. A configuration that cannot hold the payload at all gives 0. Solved with clarabel
//!   ([`BalancedCapability`]): ~40 us per solve, four solves per [`Dib::step`] with two
//!   commands, and clarabel allocates on each solve.
//!
//! Which to use: the closed form is the paper's metric, costs ~30 ns and its thresholds
//! (0.92 / 0.88) are the paper's; as a ratio of two overestimates it tracks how much the
//! obstacles have deformed the cables that pull along `d`, which is what Eqs. 33-34 need. It is
//! the default. The LP is what the tension distribution can really deliver while the payload
//! is held level; it is much smaller (default formation: 6.76 N sideways against 18.3 N) and
//! more sensitive (a 1 deg push at 65 deg elevation costs 10 % against 4 %), so it blocks
//! earlier and needs its own thresholds. Prefer it when the DIB must guarantee the reference
//! acceleration stays realisable (heavy payloads, high elevations) and the cycle can afford
//! ~0.2 ms, or for monitoring.
//!
//! Eqs. 33-34: with `ratio = f(d, N_ref) / f(d, N_des)`, the output is zero (the DIB is active)
//! when `ratio <= eps` and `f(d, N_des) != 0`, otherwise the input passes. `f(d, N_des) <=
//! min_capability` counts as zero. The reported ratio is 1 when it is undefined: no command
//! (`d = 0`, as the paper sets it for Fig. 15) or no desired capability along `d`.

use acts_model::{MAX_CABLES, ParamError, WrenchMatrix};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::{Vector3, Vector6};

/// Translational threshold `eps_trn` of the paper's simulation (section 5.1.1).
pub const EPS_TRN_PAPER: f64 = 0.92;
/// Rotational threshold `eps_rot` (section 5.1.2).
pub const EPS_ROT_PAPER: f64 = 0.88;

/// How the DIB measures the force (torque) the cables can exert along a direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CapabilityMetric {
    /// Eq. 32 in closed form: each tension at the bound that helps along `d`.
    #[default]
    ClosedForm,
    /// LP with the rest of the wrench at gravity compensation (clarabel, allocates).
    BalancedLp,
}

/// DIB parameters. Build with a struct literal or [`Default`], check with [`Self::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DibParams {
    /// Active cables, `1..=MAX_CABLES` (default 8).
    pub m: usize,
    /// Task dimension of the LP metric: 6 (full pose, default) or 3 (position only, moments
    /// free, as in the paper's Fig. 8 example). The closed form ignores it.
    pub task_dim: usize,
    /// Lower tension bound in N (default 0.1, section 5).
    pub t_min: f64,
    /// Upper tension bound in N (default 10).
    pub t_max: f64,
    /// Eq. 33 threshold in (0, 1) (default 0.92).
    pub eps_trn: f64,
    /// Eq. 34 threshold in (0, 1) (default 0.88).
    pub eps_rot: f64,
    /// Capability metric (default closed form).
    pub metric: CapabilityMetric,
    /// Payload mass in kg for the gravity wrench `w_g = [0, 0, m g, 0, 0, 0]` of the LP
    /// metric (the payload frame's origin is the CoM, so gravity has no moment). Default 1.5.
    pub payload_mass: f64,
    /// `f(d, N_des)` at or below this (N or N m) counts as zero in Eqs. 33-34 (default 1e-9).
    pub min_capability: f64,
}

impl Default for DibParams {
    fn default() -> Self {
        Self {
            m: 8,
            task_dim: 6,
            t_min: 0.1,
            t_max: 10.0,
            eps_trn: EPS_TRN_PAPER,
            eps_rot: EPS_ROT_PAPER,
            metric: CapabilityMetric::ClosedForm,
            payload_mass: 1.5,
            min_capability: 1e-9,
        }
    }
}

impl DibParams {
    /// Checks every field; the error names the first bad one and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(1..=MAX_CABLES).contains(&self.m) {
            return Err(ParamError::new("m", self.m as f64));
        }
        if self.task_dim != 3 && self.task_dim != 6 {
            return Err(ParamError::new("task_dim", self.task_dim as f64));
        }
        check_bounds(self.t_min, self.t_max)?;
        for (field, eps) in [("eps_trn", self.eps_trn), ("eps_rot", self.eps_rot)] {
            if !(eps > 0.0 && eps < 1.0) {
                return Err(ParamError::new(field, eps));
            }
        }
        if !(self.payload_mass.is_finite() && self.payload_mass > 0.0) {
            return Err(ParamError::new("payload_mass", self.payload_mass));
        }
        if !(self.min_capability.is_finite() && self.min_capability >= 0.0) {
            return Err(ParamError::new("min_capability", self.min_capability));
        }
        Ok(())
    }

    /// Gravity-compensation wrench the cables must supply, `[0, 0, m g, 0, 0, 0]`.
    pub fn gravity_wrench(&self) -> Vector6<f64> {
        acts_model::gravity_wrench(self.payload_mass)
    }
}

fn check_bounds(t_min: f64, t_max: f64) -> Result<(), ParamError> {
    if !(t_min.is_finite() && t_min >= 0.0) {
        return Err(ParamError::new("t_min", t_min));
    }
    if !(t_max.is_finite() && t_max > t_min) {
        return Err(ParamError::new("t_max", t_max));
    }
    Ok(())
}

/// Eq. 31: unit direction of `v`, or zero when `v` is zero or not finite.
pub fn input_direction(v: &Vector3<f64>) -> Vector3<f64> {
    let scale = v.amax();
    if !(v.iter().all(|c| c.is_finite()) && scale > 0.0) {
        return Vector3::zeros();
    }
    // Scaling by the largest entry first avoids overflow and underflow in the norm.
    let w = v / scale;
    w / w.norm()
}

/// Eq. 32 closed form on rows `row..row + 3` of `a` (first `m` columns, `m` capped at
/// `MAX_CABLES`).
fn closed_form(
    d: &Vector3<f64>,
    a: &WrenchMatrix,
    row: usize,
    m: usize,
    t_min: f64,
    t_max: f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..m.min(MAX_CABLES) {
        let c = d.x * a[(row, i)] + d.y * a[(row + 1, i)] + d.z * a[(row + 2, i)];
        sum += if c > 0.0 { t_max * c } else { t_min * c };
    }
    sum.max(0.0)
}

/// Eq. 32, `f(d, N)`: largest cable force along `d` over `t_min <= t <= t_max`, N.
pub fn max_force(d: &Vector3<f64>, a: &WrenchMatrix, m: usize, t_min: f64, t_max: f64) -> f64 {
    closed_form(d, a, 0, m, t_min, t_max)
}

/// Eq. 32, `tau(d, N)`: largest cable moment about the CoM along `d`, N m.
pub fn max_torque(d: &Vector3<f64>, a: &WrenchMatrix, m: usize, t_min: f64, t_max: f64) -> f64 {
    closed_form(d, a, 3, m, t_min, t_max)
}

/// The LP of [`CapabilityMetric::BalancedLp`] did not finish (clarabel's status).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LpError(pub SolverStatus);

impl core::fmt::Display for LpError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "capability LP failed: {:?}", self.0)
    }
}

impl std::error::Error for LpError {}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    Translation,
    Rotation,
}

/// One clarabel problem: variables `x = [t_1..t_m, s]`, rows
/// `[E  -c] x = h` (zero cone), `t <= t_max`, `-t <= -t_min` (nonnegative cone).
struct ChannelLp {
    channel: Channel,
    m: usize,
    /// Equality rows: the task rows of `A`, plus the row `d^T M t - s = d^T w_rot` for the
    /// rotation channel when the task has no moment rows.
    n_eq: usize,
    task_dim: usize,
    hold: Vector6<f64>,
    nzval: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
}

impl ChannelLp {
    fn new(
        channel: Channel,
        m: usize,
        task_dim: usize,
        t_min: f64,
        t_max: f64,
        hold: Vector6<f64>,
    ) -> Self {
        let n_eq = match (channel, task_dim) {
            (Channel::Rotation, 3) => 4,
            _ => task_dim,
        };
        let mut b = vec![0.0; n_eq + 2 * m];
        b[n_eq..n_eq + m].fill(t_max);
        b[n_eq + m..].fill(-t_min);
        let mut q = vec![0.0; m + 1];
        q[m] = -1.0;
        // Explicit zeros stay in the pattern and presolve is off, so update_A/update_b apply.
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .build()
            .unwrap_or_default();
        Self {
            channel,
            m,
            n_eq,
            task_dim,
            hold,
            nzval: vec![0.0; m * (n_eq + 2) + n_eq],
            b,
            q,
            settings,
            solver: None,
        }
    }

    /// Fills the matrix values and the equality right-hand side for direction `d`; returns the
    /// offset `d^T w_g` (force or moment part) between `s` and the capability.
    fn fill(&mut self, d: &Vector3<f64>, a: &WrenchMatrix) -> f64 {
        let (m, n_eq) = (self.m, self.n_eq);
        let moment_row = self.channel == Channel::Rotation && self.task_dim == 3;
        for i in 0..m {
            let col = &mut self.nzval[i * (n_eq + 2)..(i + 1) * (n_eq + 2)];
            for k in 0..self.task_dim {
                col[k] = a[(k, i)];
            }
            if moment_row {
                col[3] = d.x * a[(3, i)] + d.y * a[(4, i)] + d.z * a[(5, i)];
            }
            col[n_eq] = 1.0;
            col[n_eq + 1] = -1.0;
        }
        // Column of s: -c with c = [d; 0], [0; d], or e_4 for the extra moment row.
        let s_col = &mut self.nzval[m * (n_eq + 2)..];
        s_col.fill(0.0);
        let first = match self.channel {
            Channel::Translation => 0,
            Channel::Rotation => 3,
        };
        if moment_row {
            s_col[3] = -1.0;
        } else {
            for k in 0..3 {
                s_col[first + k] = -d[k];
            }
        }
        for k in 0..self.task_dim {
            self.b[k] = self.hold[k];
        }
        let offset = d.dot(&self.hold.fixed_rows::<3>(first));
        if moment_row {
            self.b[3] = offset;
        }
        offset
    }

    fn build(&self) -> Option<DefaultSolver<f64>> {
        let (m, n_eq) = (self.m, self.n_eq);
        let colptr = (0..=m)
            .map(|i| i * (n_eq + 2))
            .chain([m * (n_eq + 2) + n_eq])
            .collect();
        let rowval = (0..m)
            .flat_map(|i| (0..n_eq).chain([n_eq + i, n_eq + m + i]))
            .chain(0..n_eq)
            .collect();
        let a = CscMatrix::new(n_eq + 2 * m, m + 1, colptr, rowval, self.nzval.clone());
        let p = CscMatrix::zeros((m + 1, m + 1));
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(n_eq), NonnegativeConeT(2 * m)];
        DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, self.settings.clone()).ok()
    }

    fn solve(&mut self, d: &Vector3<f64>, a: &WrenchMatrix) -> Result<f64, LpError> {
        let offset = self.fill(d, a);
        let updated = match &mut self.solver {
            Some(s) => s.update_A(&self.nzval).is_ok() && s.update_b(&self.b).is_ok(),
            None => false,
        };
        if !updated {
            self.solver = self.build();
        }
        let Some(solver) = self.solver.as_mut() else {
            return Err(LpError(SolverStatus::NumericalError));
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Ok((solver.solution.x[self.m] + offset).max(0.0))
            }
            // The configuration cannot hold the payload at all: no capability.
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(0.0),
            status => Err(LpError(status)),
        }
    }
}

/// The LP metric: largest cable force (moment) along `d` with the rest of the cable wrench at
/// `hold`. Built on the first call of each channel, then updated in place (`update_A`,
/// `update_b`; presolve off, explicit zeros kept, the first problem's equilibration reused).
/// Every solve allocates inside clarabel.
pub struct BalancedCapability {
    trn: ChannelLp,
    rot: ChannelLp,
}

impl BalancedCapability {
    /// `m` cables, task dimension 3 or 6, tension bounds in N, `hold` the gravity-compensation
    /// wrench (N, N m about the CoM, world frame).
    pub fn new(
        m: usize,
        task_dim: usize,
        t_min: f64,
        t_max: f64,
        hold: Vector6<f64>,
    ) -> Result<Self, ParamError> {
        if !(1..=MAX_CABLES).contains(&m) {
            return Err(ParamError::new("m", m as f64));
        }
        if task_dim != 3 && task_dim != 6 {
            return Err(ParamError::new("task_dim", task_dim as f64));
        }
        check_bounds(t_min, t_max)?;
        if let Some(bad) = hold.iter().find(|h| !h.is_finite()) {
            return Err(ParamError::new("hold", *bad));
        }
        Ok(Self {
            trn: ChannelLp::new(Channel::Translation, m, task_dim, t_min, t_max, hold),
            rot: ChannelLp::new(Channel::Rotation, m, task_dim, t_min, t_max, hold),
        })
    }

    /// Largest cable force along the unit vector `d` (N); 0 for `d = 0` or if `hold` is
    /// infeasible.
    pub fn force(&mut self, d: &Vector3<f64>, a: &WrenchMatrix) -> Result<f64, LpError> {
        if *d == Vector3::zeros() {
            return Ok(0.0);
        }
        self.trn.solve(d, a)
    }

    /// Largest cable moment about the CoM along the unit vector `d` (N m).
    pub fn torque(&mut self, d: &Vector3<f64>, a: &WrenchMatrix) -> Result<f64, LpError> {
        if *d == Vector3::zeros() {
            return Ok(0.0);
        }
        self.rot.solve(d, a)
    }
}

/// Inputs of one DIB step (world frame).
#[derive(Clone, Copy, Debug)]
pub struct DibInput<'a> {
    /// Operator's payload velocity, m/s.
    pub p_dot_hmn: Vector3<f64>,
    /// Obstacle reaction on the payload (Eq. 27), m/s.
    pub p_dot_obs: Vector3<f64>,
    /// Operator's payload angular velocity, rad/s.
    pub omega_hmn: Vector3<f64>,
    /// Wrench matrix of `N_ref` (Eq. 21).
    pub a_ref: &'a WrenchMatrix,
    /// Wrench matrix of `N_des`.
    pub a_des: &'a WrenchMatrix,
}

/// How a channel's output was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelStatus {
    /// Normal operation.
    Ok,
    /// Non-finite command or wrench matrix: the output is zero and the DIB reported active.
    InvalidInput,
    /// The LP failed (clarabel status): the closed form was used for both configurations.
    LpFallback(SolverStatus),
}

/// Result of one DIB channel (Eq. 33 or 34).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelOutput {
    /// DIB velocity: the input, or zero when blocked (m/s or rad/s).
    pub velocity: Vector3<f64>,
    /// `f(d, N_ref) / f(d, N_des)`; 1 when undefined (no command, no desired capability).
    pub ratio: f64,
    /// True when the command is blocked.
    pub active: bool,
    /// Capability along `d` in `N_ref` (N or N m).
    pub capability_ref: f64,
    /// Capability along `d` in `N_des`.
    pub capability_des: f64,
    /// Diagnostic status.
    pub status: ChannelStatus,
}

impl ChannelOutput {
    fn invalid() -> Self {
        Self {
            velocity: Vector3::zeros(),
            ratio: 0.0,
            active: true,
            capability_ref: 0.0,
            capability_des: 0.0,
            status: ChannelStatus::InvalidInput,
        }
    }
}

/// DIB outputs: `p_dot_DIB` (Eq. 33) and `omega_DIB` (Eq. 34).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DibOutput {
    /// Translational channel.
    pub trn: ChannelOutput,
    /// Rotational channel.
    pub rot: ChannelOutput,
}

/// The dynamic input boundary. No allocation per step with the closed-form metric.
pub struct Dib {
    params: DibParams,
    lp: Option<BalancedCapability>,
}

impl Dib {
    /// Validates `params`; the LP metric's solvers are built on first use.
    pub fn new(params: DibParams) -> Result<Self, ParamError> {
        params.validate()?;
        let lp = match params.metric {
            CapabilityMetric::ClosedForm => None,
            CapabilityMetric::BalancedLp => Some(BalancedCapability::new(
                params.m,
                params.task_dim,
                params.t_min,
                params.t_max,
                params.gravity_wrench(),
            )?),
        };
        Ok(Self { params, lp })
    }

    /// Parameters in use.
    pub fn params(&self) -> &DibParams {
        &self.params
    }

    /// Eqs. 31-34 for one cycle.
    pub fn step(&mut self, input: &DibInput<'_>) -> DibOutput {
        let m = self.params.m;
        let finite = |a: &WrenchMatrix| a.columns(0, m).iter().all(|x| x.is_finite());
        if !(finite(input.a_ref) && finite(input.a_des)) {
            return DibOutput {
                trn: ChannelOutput::invalid(),
                rot: ChannelOutput::invalid(),
            };
        }
        let v_trn = input.p_dot_hmn + input.p_dot_obs;
        DibOutput {
            trn: self.channel(Channel::Translation, &v_trn, input),
            rot: self.channel(Channel::Rotation, &input.omega_hmn, input),
        }
    }

    fn channel(
        &mut self,
        channel: Channel,
        v: &Vector3<f64>,
        input: &DibInput<'_>,
    ) -> ChannelOutput {
        if !v.iter().all(|x| x.is_finite()) {
            return ChannelOutput::invalid();
        }
        let p = &self.params;
        let d = input_direction(v); // Eq. 31
        let (eps, row) = match channel {
            Channel::Translation => (p.eps_trn, 0),
            Channel::Rotation => (p.eps_rot, 3),
        };
        // Eq. 32 in closed form for both configurations.
        let closed_pair = || {
            (
                closed_form(&d, input.a_ref, row, p.m, p.t_min, p.t_max),
                closed_form(&d, input.a_des, row, p.m, p.t_min, p.t_max),
            )
        };
        let mut status = ChannelStatus::Ok;
        let (f_ref, f_des) = match (&mut self.lp, d == Vector3::zeros()) {
            (_, true) => (0.0, 0.0),
            (None, false) => closed_pair(),
            (Some(lp), false) => {
                let mut solve = |a: &WrenchMatrix| match channel {
                    Channel::Translation => lp.force(&d, a),
                    Channel::Rotation => lp.torque(&d, a),
                };
                match solve(input.a_ref).and_then(|r| Ok((r, solve(input.a_des)?))) {
                    Ok(pair) => pair,
                    Err(LpError(s)) => {
                        status = ChannelStatus::LpFallback(s);
                        closed_pair()
                    }
                }
            }
        };
        // Eqs. 33-34.
        let defined = f_des > p.min_capability;
        let ratio = if defined { f_ref / f_des } else { 1.0 };
        let active = defined && ratio <= eps;
        ChannelOutput {
            velocity: if active { Vector3::zeros() } else { *v },
            ratio,
            active,
            capability_ref: f_ref,
            capability_des: f_des,
            status,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_model::wrench_matrix;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const T_MIN: f64 = 0.1;
    const T_MAX: f64 = 10.0;

    fn unit(elevation_deg: f64, azimuth_deg: f64) -> Vector3<f64> {
        let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
        Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
    }

    /// The default system (config/hover.toml): attachment i on a 0.28 m circle at z = 0.1,
    /// 20 deg ahead of / behind its cable's azimuth 45 i deg.
    fn attachments() -> [Vector3<f64>; 8] {
        core::array::from_fn(|i| {
            let off = if i % 2 == 0 { 20.0 } else { -20.0 };
            let th = (45.0 * i as f64 + off).to_radians();
            Vector3::new(0.28 * th.cos(), 0.28 * th.sin(), 0.1)
        })
    }

    /// Wrench matrix of the default system with per-cable elevations (deg).
    fn default_system(elevation_deg: [f64; 8]) -> WrenchMatrix {
        let n: [Vector3<f64>; 8] =
            core::array::from_fn(|i| unit(elevation_deg[i], 45.0 * i as f64));
        wrench_matrix(&n, &attachments()).unwrap()
    }

    /// Cables 0, 1, 7 (azimuths 0, 45, 315 deg: the ones pulling toward +x) at `pushed`.
    fn pushed_plus_x(nominal: f64, pushed: f64) -> [f64; 8] {
        let mut e = [nominal; 8];
        for i in [0, 1, 7] {
            e[i] = pushed;
        }
        e
    }

    fn input<'a>(
        p_dot: Vector3<f64>,
        a_ref: &'a WrenchMatrix,
        a_des: &'a WrenchMatrix,
    ) -> DibInput<'a> {
        DibInput {
            p_dot_hmn: p_dot,
            p_dot_obs: Vector3::zeros(),
            omega_hmn: Vector3::zeros(),
            a_ref,
            a_des,
        }
    }

    fn lp_params() -> DibParams {
        DibParams {
            metric: CapabilityMetric::BalancedLp,
            ..DibParams::default()
        }
    }

    #[test]
    fn dib_direction_eq31() {
        let d = input_direction(&Vector3::new(3.0, 4.0, 0.0));
        assert!((d - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
        assert_eq!(input_direction(&Vector3::zeros()), Vector3::zeros());
        // No overflow or underflow in the norm.
        let d = input_direction(&Vector3::new(1e300, -1e300, 0.0));
        assert!((d - Vector3::new(1.0, -1.0, 0.0) / 2f64.sqrt()).norm() < 1e-15);
        let d = input_direction(&Vector3::new(0.0, 0.0, 1e-310));
        assert_eq!(d, Vector3::z());
        assert_eq!(
            input_direction(&Vector3::new(f64::NAN, 1.0, 0.0)),
            Vector3::zeros()
        );
    }

    #[test]
    fn dib_closed_form_hand_values_and_vertex_optimality() {
        let a = default_system([40.0; 8]);
        let c40 = 40f64.to_radians().cos();
        // +x: cables at 0, +-45 deg pull with t_max, those at 180, +-135 deg hold t_min.
        let s = 1.0 + 2.0 * 45f64.to_radians().cos();
        let f = max_force(&Vector3::x(), &a, 8, T_MIN, T_MAX);
        assert!((f - (T_MAX - T_MIN) * c40 * s).abs() < 1e-12);
        assert!((f - 18.309_01).abs() < 1e-5, "{f}");
        // Up: every cable at t_max, 8 * 10 N * sin 40 deg = 51.42 N; down: nothing.
        let up = max_force(&Vector3::z(), &a, 8, T_MIN, T_MAX);
        assert!((up - 80.0 * 40f64.to_radians().sin()).abs() < 1e-12);
        assert_eq!(max_force(&-Vector3::z(), &a, 8, T_MIN, T_MAX), 0.0);
        // Yaw: (b_i x n_i)_z = -+0.28 cos 40 sin 20: 4 cables at t_max, 4 at t_min.
        let k = 0.28 * c40 * 20f64.to_radians().sin();
        let yaw = max_torque(&Vector3::z(), &a, 8, T_MIN, T_MAX);
        assert!((yaw - 4.0 * k * (T_MAX - T_MIN)).abs() < 1e-12, "{yaw}");
        // The closed form is the maximum over all 2^8 vertices of the tension box.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let d = input_direction(&Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)));
            for row in [0, 3] {
                let mut best = 0.0f64;
                for mask in 0u32..256 {
                    let mut v = 0.0;
                    for i in 0..8 {
                        let ti = if mask >> i & 1 == 1 { T_MAX } else { T_MIN };
                        v += ti * d.dot(&a.fixed_view::<3, 1>(row, i));
                    }
                    best = best.max(v);
                }
                let cf = closed_form(&d, &a, row, 8, T_MIN, T_MAX);
                assert!((cf - best).abs() < 1e-12, "{cf} vs {best}");
            }
        }
    }

    /// Fig. 8 on the 8-cable system: obstacles raise the cables pulling toward +x.
    fn fig8(params: DibParams) {
        let mut dib = Dib::new(params).unwrap();
        let a_des = default_system([40.0; 8]);
        let a_ref = default_system(pushed_plus_x(40.0, 55.0));
        let (c40, c55) = (40f64.to_radians().cos(), 55f64.to_radians().cos());

        // Toward the wall: blocked, the DIB outputs zero.
        let out = dib
            .step(&input(Vector3::new(0.5, 0.0, 0.0), &a_ref, &a_des))
            .trn;
        assert!(out.active && out.ratio <= EPS_TRN_PAPER, "{out:?}");
        assert_eq!(out.velocity, Vector3::zeros());
        if params.metric == CapabilityMetric::ClosedForm {
            // (10 cos 55 - 0.1 cos 40) / (9.9 cos 40) = 0.7462
            let expected = (T_MAX * c55 - T_MIN * c40) / ((T_MAX - T_MIN) * c40);
            assert!((out.ratio - expected).abs() < 1e-12);
            assert!((out.ratio - 0.746_22).abs() < 1e-5, "{}", out.ratio);
        }

        // Away from the wall (the obstacle reaction adds to the operator's command): passes.
        let inp = DibInput {
            p_dot_obs: Vector3::new(-0.1, 0.0, 0.0),
            ..input(Vector3::new(-0.5, 0.0, 0.0), &a_ref, &a_des)
        };
        let out = dib.step(&inp).trn;
        assert!(!out.active && out.ratio > EPS_TRN_PAPER, "{out:?}");
        assert_eq!(out.velocity, Vector3::new(-0.6, 0.0, 0.0));
        if params.metric == CapabilityMetric::ClosedForm {
            // (10 cos 40 - 0.1 cos 55) / (9.9 cos 40) = 1.0025
            let expected = (T_MAX * c40 - T_MIN * c55) / ((T_MAX - T_MIN) * c40);
            assert!((out.ratio - expected).abs() < 1e-12);
        }

        // The operator shrinks the formation to 65 deg: N_des follows, the obstacle no longer
        // pushes and N_ref = N_des: ratio 1, the command toward +x passes.
        let a_des = default_system([65.0; 8]);
        let out = dib
            .step(&input(Vector3::new(0.5, 0.0, 0.0), &a_des, &a_des))
            .trn;
        assert!(!out.active, "{out:?}");
        assert!((out.ratio - 1.0).abs() < 1e-6, "{}", out.ratio);
        assert_eq!(out.velocity, Vector3::new(0.5, 0.0, 0.0));
        // Still pushed by 1 deg: (10 cos 66 - 0.1 cos 65) / (9.9 cos 65) = 0.962 > 0.92.
        let a_ref = default_system(pushed_plus_x(65.0, 66.0));
        let out = dib
            .step(&input(Vector3::new(0.5, 0.0, 0.0), &a_ref, &a_des))
            .trn;
        assert!(!out.active && out.ratio > EPS_TRN_PAPER, "{out:?}");
        if params.metric == CapabilityMetric::ClosedForm {
            let (c65, c66) = (65f64.to_radians().cos(), 66f64.to_radians().cos());
            let expected = (T_MAX * c66 - T_MIN * c65) / ((T_MAX - T_MIN) * c65);
            assert!((out.ratio - expected).abs() < 1e-12);
            assert!((out.ratio - 0.962_04).abs() < 1e-5, "{}", out.ratio);
        }
    }

    #[test]
    fn dib_fig8_closed_form() {
        fig8(DibParams::default());
    }

    #[test]
    fn dib_fig8_balanced_lp_position_task() {
        // Fig. 8's setting: position task (n = 3), moments free.
        fig8(DibParams {
            task_dim: 3,
            ..lp_params()
        });
    }

    /// Reference LP by vertex enumeration: max `g.t + s` (or `g.t` without `s`) subject to
    /// `E t - c s = h`, `T_MIN <= t <= T_MAX`, `s` free: every vertex has `m + 1 - rows`
    /// (or `m - rows`) tensions at a bound; solve for the rest, keep the feasible best.
    fn lp_by_vertices(
        e: &nalgebra::DMatrix<f64>,
        c: Option<&nalgebra::DVector<f64>>,
        h: &nalgebra::DVector<f64>,
        g: &nalgebra::DVector<f64>,
    ) -> Option<f64> {
        let (rows, m) = e.shape();
        let basic = rows - usize::from(c.is_some());
        let mut best: Option<f64> = None;
        for set in 0u32..(1 << m) {
            if set.count_ones() as usize != basic {
                continue;
            }
            let free: Vec<usize> = (0..m).filter(|i| set >> i & 1 == 1).collect();
            let fixed: Vec<usize> = (0..m).filter(|i| set >> i & 1 == 0).collect();
            for bounds in 0u32..(1 << fixed.len()) {
                let mut t = vec![0.0; m];
                for (k, &i) in fixed.iter().enumerate() {
                    t[i] = if bounds >> k & 1 == 1 { T_MAX } else { T_MIN };
                }
                let mut mat = nalgebra::DMatrix::zeros(rows, rows);
                let mut rhs = h.clone();
                for r in 0..rows {
                    for (k, &i) in free.iter().enumerate() {
                        mat[(r, k)] = e[(r, i)];
                    }
                    if let Some(c) = c {
                        mat[(r, basic)] = -c[r];
                    }
                    for &i in &fixed {
                        rhs[r] -= e[(r, i)] * t[i];
                    }
                }
                if mat.determinant().abs() < 1e-10 {
                    continue;
                }
                let Some(x) = mat.lu().solve(&rhs) else {
                    continue;
                };
                if free
                    .iter()
                    .enumerate()
                    .any(|(k, _)| !(T_MIN - 1e-9..=T_MAX + 1e-9).contains(&x[k]))
                {
                    continue;
                }
                for (k, &i) in free.iter().enumerate() {
                    t[i] = x[k];
                }
                let s = if c.is_some() { x[basic] } else { 0.0 };
                let value = g.dot(&nalgebra::DVector::from_vec(t)) + s;
                best = Some(best.map_or(value, |b| b.max(value)));
            }
        }
        best
    }

    /// The LP metric's force (translation) by vertex enumeration, task rows `0..task`.
    fn force_by_vertices(d: &Vector3<f64>, a: &WrenchMatrix, m: usize, task: usize) -> f64 {
        let w_g = DibParams::default().gravity_wrench();
        let e = nalgebra::DMatrix::from_fn(task, m, |r, i| a[(r, i)]);
        let mut c = nalgebra::DVector::zeros(task);
        c.rows_mut(0, 3).copy_from(d);
        let h = nalgebra::DVector::from_fn(task, |r, _| w_g[r]);
        let g = nalgebra::DVector::zeros(m);
        // capability = d.f_g + s
        lp_by_vertices(&e, Some(&c), &h, &g)
            .map_or(0.0, |s| (s + d.dot(&w_g.fixed_rows::<3>(0))).max(0.0))
    }

    /// The LP metric's torque by vertex enumeration: full task (`s` along `[0; d]`) or, with
    /// `task = 3`, `max d^T M t` with the forces at gravity compensation.
    fn torque_by_vertices(d: &Vector3<f64>, a: &WrenchMatrix, m: usize, task: usize) -> f64 {
        let w_g = DibParams::default().gravity_wrench();
        let e = nalgebra::DMatrix::from_fn(task, m, |r, i| a[(r, i)]);
        let h = nalgebra::DVector::from_fn(task, |r, _| w_g[r]);
        let best = if task == 6 {
            let mut c = nalgebra::DVector::zeros(6);
            c.rows_mut(3, 3).copy_from(d);
            lp_by_vertices(&e, Some(&c), &h, &nalgebra::DVector::zeros(m))
        } else {
            let g = nalgebra::DVector::from_fn(m, |i, _| d.dot(&a.fixed_view::<3, 1>(3, i)));
            lp_by_vertices(&e, None, &h, &g)
        };
        best.map_or(0.0, |v| v.max(0.0))
    }

    #[test]
    fn dib_lp_matches_vertex_enumeration() {
        let w_g = DibParams::default().gravity_wrench();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut configs = vec![
            default_system([40.0; 8]),
            default_system(pushed_plus_x(40.0, 55.0)),
        ];
        for _ in 0..4 {
            let n: [Vector3<f64>; 8] = core::array::from_fn(|i| {
                unit(
                    rng.random_range(25.0..75.0),
                    45.0 * i as f64 + rng.random_range(-15.0..15.0),
                )
            });
            configs.push(wrench_matrix(&n, &attachments()).unwrap());
        }
        for task in [6, 3] {
            let mut lp = BalancedCapability::new(8, task, T_MIN, T_MAX, w_g).unwrap();
            for a in &configs {
                let mut dirs = vec![Vector3::x(), -Vector3::x(), Vector3::z()];
                dirs.push(input_direction(&Vector3::from_fn(|_, _| {
                    rng.random_range(-1.0..1.0)
                })));
                for d in dirs {
                    let (f, f_ref) = (lp.force(&d, a).unwrap(), force_by_vertices(&d, a, 8, task));
                    assert!(
                        (f - f_ref).abs() < 1e-6,
                        "task {task}, d {d:?}: {f} vs {f_ref}"
                    );
                    let (t, t_ref) = (
                        lp.torque(&d, a).unwrap(),
                        torque_by_vertices(&d, a, 8, task),
                    );
                    assert!(
                        (t - t_ref).abs() < 1e-6,
                        "task {task}, d {d:?}: {t} vs {t_ref}"
                    );
                }
            }
        }
    }

    #[test]
    fn dib_lp_full_wrench_fig8_numbers() {
        // Holding the payload level (no moment about the CoM, attachments 0.1 m above it and
        // 20 deg off the cable azimuths) limits a lateral force far below Eq. 32's closed form:
        // nominal formation 6.76 N along +x against 18.31 N.
        let a_des = default_system([40.0; 8]);
        let a_ref = default_system(pushed_plus_x(40.0, 55.0));
        let mut dib = Dib::new(lp_params()).unwrap();
        let plus = dib.step(&input(Vector3::x(), &a_ref, &a_des)).trn;
        let minus = dib.step(&input(-Vector3::x(), &a_ref, &a_des)).trn;
        for (out, d) in [(plus, Vector3::x()), (minus, -Vector3::x())] {
            assert!((out.capability_des - force_by_vertices(&d, &a_des, 8, 6)).abs() < 1e-6);
            assert!((out.capability_ref - force_by_vertices(&d, &a_ref, 8, 6)).abs() < 1e-6);
        }
        assert!((plus.capability_des - 6.761_3).abs() < 1e-3, "{plus:?}");
        assert!(
            (minus.capability_des - plus.capability_des).abs() < 1e-6,
            "C4 symmetry"
        );
        // Toward the wall: 1.28 N left, ratio 0.19, blocked; away: 7.44 N, ratio 1.10.
        assert!(
            plus.active && (plus.ratio - 0.189_2).abs() < 1e-3,
            "{plus:?}"
        );
        assert!(
            !minus.active && (minus.ratio - 1.101).abs() < 1e-3,
            "{minus:?}"
        );
        // Shrunk to 65 deg: 2.0 N laterally. N_ref = N_des passes; still pushed by 1 deg the
        // strict metric loses 10 % (ratio 0.90, blocked at 0.92) where the closed form loses
        // 4 % (0.962): thresholds tuned for one metric do not carry over to the other.
        let a_des = default_system([65.0; 8]);
        let out = dib.step(&input(Vector3::x(), &a_des, &a_des)).trn;
        assert!(!out.active && (out.ratio - 1.0).abs() < 1e-6);
        assert!((out.capability_des - 2.000_8).abs() < 1e-3, "{out:?}");
        let a_ref = default_system(pushed_plus_x(65.0, 66.0));
        let out = dib.step(&input(Vector3::x(), &a_ref, &a_des)).trn;
        assert!(out.active && (out.ratio - 0.901).abs() < 1e-3, "{out:?}");
    }

    #[test]
    fn dib_fig8_four_cables_position_only() {
        // Fig. 8 itself: 4 robots, position task (n = 3); cable 0 pulls toward +x.
        let n_of = |e0: f64| {
            [
                unit(e0, 0.0),
                unit(40.0, 90.0),
                unit(40.0, 180.0),
                unit(40.0, 270.0),
            ]
        };
        let b = [Vector3::zeros(); 4];
        let a_des = wrench_matrix(&n_of(40.0), &b).unwrap();
        let a_ref = wrench_matrix(&n_of(75.0), &b).unwrap();
        for metric in [CapabilityMetric::ClosedForm, CapabilityMetric::BalancedLp] {
            let params = DibParams {
                m: 4,
                task_dim: 3,
                metric,
                ..DibParams::default()
            };
            let mut dib = Dib::new(params).unwrap();
            let out = dib.step(&input(Vector3::x(), &a_ref, &a_des)).trn;
            // Only cable 0 pulls toward +x: the ratio is about cos 75 / cos 40 = 0.34.
            assert!(out.active && out.ratio < 0.35, "{metric:?}: {out:?}");
            let out = dib.step(&input(-Vector3::x(), &a_ref, &a_des)).trn;
            assert!(!out.active && out.ratio > 0.99, "{metric:?}: {out:?}");
        }
    }

    #[test]
    fn dib_zero_command_ratio_one() {
        let mut dib = Dib::new(DibParams::default()).unwrap();
        let a_des = default_system([40.0; 8]);
        let a_ref = default_system([90.0; 8]); // degenerate: would block any lateral command
        let out = dib.step(&input(Vector3::zeros(), &a_ref, &a_des));
        for ch in [out.trn, out.rot] {
            assert_eq!(ch.ratio, 1.0);
            assert!(!ch.active);
            assert_eq!(ch.velocity, Vector3::zeros());
            assert_eq!(ch.status, ChannelStatus::Ok);
        }
        // Equal and opposite operator and obstacle inputs also cancel to no command.
        let inp = DibInput {
            p_dot_obs: Vector3::new(-0.2, 0.1, 0.0),
            ..input(Vector3::new(0.2, -0.1, 0.0), &a_ref, &a_des)
        };
        assert_eq!(dib.step(&inp).trn.ratio, 1.0);
    }

    #[test]
    fn dib_vertical_cables_have_no_lateral_capability() {
        let vertical = default_system([90.0; 8]);
        let nominal = default_system([40.0; 8]);
        for d in [
            Vector3::x(),
            Vector3::y(),
            input_direction(&Vector3::new(1.0, -2.0, 0.0)),
        ] {
            assert!(max_force(&d, &vertical, 8, T_MIN, T_MAX) < 1e-12);
        }
        // Straight up they can pull 8 * 10 N.
        assert!((max_force(&Vector3::z(), &vertical, 8, T_MIN, T_MAX) - 80.0).abs() < 1e-12);
        let mut dib = Dib::new(DibParams::default()).unwrap();
        // N_ref vertical, N_des nominal: ratio 0, blocked.
        let out = dib.step(&input(Vector3::y(), &vertical, &nominal)).trn;
        assert!(out.active && out.ratio < 1e-12, "{out:?}");
        // N_des vertical too: f(d, N_des) = 0, so Eq. 33 lets the command pass, ratio 1.
        let out = dib.step(&input(Vector3::y(), &vertical, &vertical)).trn;
        assert!(
            !out.active && out.ratio == 1.0 && out.capability_des < 1e-12,
            "{out:?}"
        );
        assert_eq!(out.velocity, Vector3::y());
        // The LP agrees: no lateral force with the weight held by vertical cables.
        let mut lp =
            BalancedCapability::new(8, 6, T_MIN, T_MAX, DibParams::default().gravity_wrench())
                .unwrap();
        let f = lp.force(&Vector3::x(), &vertical).unwrap();
        assert!(f < 1e-6, "{f}");
    }

    #[test]
    fn dib_thresholds_differ_between_channels() {
        // All cables of N_ref raised to cos e = 0.9 cos 40 deg: every lateral force and the yaw
        // moment (b x n)_z scale by cos e, so both ratios are exactly 0.9.
        let e = (0.9 * 40f64.to_radians().cos()).acos().to_degrees();
        let a_ref = default_system([e; 8]);
        let a_des = default_system([40.0; 8]);
        let mut dib = Dib::new(DibParams::default()).unwrap();
        let inp = DibInput {
            omega_hmn: Vector3::new(0.0, 0.0, 0.2),
            ..input(Vector3::new(0.3, 0.0, 0.0), &a_ref, &a_des)
        };
        let out = dib.step(&inp);
        assert!((out.trn.ratio - 0.9).abs() < 1e-12 && (out.rot.ratio - 0.9).abs() < 1e-12);
        assert!(out.trn.active, "0.9 <= eps_trn = 0.92");
        assert!(!out.rot.active, "0.9 > eps_rot = 0.88");
        assert_eq!(out.rot.velocity, Vector3::new(0.0, 0.0, 0.2));
        // cos e = 0.87 cos 40 deg: the rotation is blocked too.
        let e = (0.87 * 40f64.to_radians().cos()).acos().to_degrees();
        let a_ref = default_system([e; 8]);
        let out = dib.step(&DibInput {
            a_ref: &a_ref,
            ..inp
        });
        assert!(out.rot.active && (out.rot.ratio - 0.87).abs() < 1e-12);
        assert_eq!(out.rot.velocity, Vector3::zeros());
    }

    #[test]
    fn dib_lp_matches_hand_values_on_symmetric_cases() {
        let w_g = DibParams::default().gravity_wrench();
        let mg = w_g[2];
        let (s40, c40) = (40f64.to_radians().sin(), 40f64.to_radians().cos());
        // 4 cables, forces only: cable 0 at t_max, cable 2 at t_min, cables 1 and 3 share
        // the rest of the weight ((mg / sin 40 - 10.1) / 2 = 6.40 N, within bounds):
        // f = 9.9 cos 40 = 7.584 N, equal to the closed form.
        let n = [
            unit(40.0, 0.0),
            unit(40.0, 90.0),
            unit(40.0, 180.0),
            unit(40.0, 270.0),
        ];
        let a4 = wrench_matrix(&n, &[Vector3::zeros(); 4]).unwrap();
        let mut lp = BalancedCapability::new(4, 3, T_MIN, T_MAX, w_g).unwrap();
        let f = lp.force(&Vector3::x(), &a4).unwrap();
        let cf = max_force(&Vector3::x(), &a4, 4, T_MIN, T_MAX);
        assert!(
            (f - 9.9 * c40).abs() < 1e-6 && (cf - 9.9 * c40).abs() < 1e-12,
            "{f} {cf}"
        );
        assert!((f - 7.583_84).abs() < 1e-5);

        // 8 cables, full wrench, straight up: all at t_max is balanced by symmetry, so both
        // give 80 sin 40 = 51.42 N.
        let a = default_system([40.0; 8]);
        let mut lp = BalancedCapability::new(8, 6, T_MIN, T_MAX, w_g).unwrap();
        let f = lp.force(&Vector3::z(), &a).unwrap();
        assert!((f - 80.0 * s40).abs() < 1e-5, "{f}");
        assert!((max_force(&Vector3::z(), &a, 8, T_MIN, T_MAX) - f).abs() < 1e-5);

        // Yaw: the closed form pulls 4 cables at 10 N (25.97 N up, the payload would climb);
        // holding the weight, sum t = mg / sin 40 and tau = k (sum t - 8 t_min), k =
        // 0.28 cos 40 sin 20: 1.621 N m against the closed form's 4 k 9.9 = 2.905 N m.
        let k = 0.28 * c40 * 20f64.to_radians().sin();
        let tau = lp.torque(&Vector3::z(), &a).unwrap();
        let expected = k * (mg / s40 - 8.0 * T_MIN);
        assert!((tau - expected).abs() < 1e-6, "{tau} vs {expected}");
        assert!((tau - 1.620_7).abs() < 1e-4, "{tau}");
        let cf = max_torque(&Vector3::z(), &a, 8, T_MIN, T_MAX);
        assert!((cf - 2.905_0).abs() < 1e-4, "{cf}");
        // Downward: gravity does it, the cables cannot push (both 0).
        assert_eq!(lp.force(&-Vector3::z(), &a).unwrap(), 0.0);
    }

    #[test]
    fn dib_lp_never_exceeds_closed_form() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let w_g = DibParams::default().gravity_wrench();
        let mut lp6 = BalancedCapability::new(8, 6, T_MIN, T_MAX, w_g).unwrap();
        let mut lp3 = BalancedCapability::new(8, 3, T_MIN, T_MAX, w_g).unwrap();
        let (mut checked, mut tighter) = (0, 0);
        for _ in 0..150 {
            let n: [Vector3<f64>; 8] = core::array::from_fn(|i| {
                unit(
                    rng.random_range(20.0..85.0),
                    45.0 * i as f64 + rng.random_range(-20.0..20.0),
                )
            });
            let a = wrench_matrix(&n, &attachments()).unwrap();
            let d = input_direction(&Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)));
            let f_cf = max_force(&d, &a, 8, T_MIN, T_MAX);
            let t_cf = max_torque(&d, &a, 8, T_MIN, T_MAX);
            for lp in [&mut lp6, &mut lp3] {
                let f = lp.force(&d, &a).unwrap();
                let t = lp.torque(&d, &a).unwrap();
                assert!(f <= f_cf + 1e-6, "force {f} > closed form {f_cf}");
                assert!(t <= t_cf + 1e-6, "torque {t} > closed form {t_cf}");
                checked += 1;
                tighter += usize::from(f < f_cf - 1e-3) + usize::from(t < t_cf - 1e-3);
            }
        }
        assert_eq!(checked, 300);
        assert!(
            tighter > 200,
            "the LP is tighter in only {tighter} of 600 cases"
        );
    }

    #[test]
    fn dib_lp_infeasible_hold_is_zero_capability() {
        // 10 kg (98 N) exceeds 8 * 10 N * sin 40 = 51 N: no configuration-wide capability.
        let a = default_system([40.0; 8]);
        let heavy = DibParams {
            payload_mass: 10.0,
            ..lp_params()
        };
        let mut dib = Dib::new(heavy).unwrap();
        let out = dib.step(&input(Vector3::x(), &a, &a)).trn;
        assert_eq!(out.status, ChannelStatus::Ok);
        assert_eq!((out.capability_ref, out.capability_des), (0.0, 0.0));
        assert!(!out.active && out.ratio == 1.0);
    }

    #[test]
    fn dib_non_finite_input_blocks_and_reports() {
        let a = default_system([40.0; 8]);
        let mut dib = Dib::new(DibParams::default()).unwrap();
        let inp = DibInput {
            omega_hmn: Vector3::new(0.0, 0.0, 0.1),
            ..input(Vector3::new(f64::NAN, 0.0, 0.0), &a, &a)
        };
        let out = dib.step(&inp);
        assert_eq!(out.trn.status, ChannelStatus::InvalidInput);
        assert!(out.trn.active && out.trn.velocity == Vector3::zeros());
        assert_eq!(out.rot.status, ChannelStatus::Ok);
        assert_eq!(out.rot.velocity, Vector3::new(0.0, 0.0, 0.1));
        let mut bad = a;
        bad[(2, 5)] = f64::INFINITY;
        let out = dib.step(&input(Vector3::x(), &bad, &a));
        assert_eq!(out.trn.status, ChannelStatus::InvalidInput);
        assert_eq!(out.rot.status, ChannelStatus::InvalidInput);
        // Columns beyond m are not read.
        let mut extra = a;
        extra[(0, 12)] = f64::NAN;
        assert_eq!(
            dib.step(&input(Vector3::x(), &extra, &a)).trn.status,
            ChannelStatus::Ok
        );
    }

    #[test]
    fn dib_params_are_validated() {
        let err = |p: DibParams| Dib::new(p).err().unwrap();
        let base = DibParams::default();
        assert!(Dib::new(base).is_ok() && Dib::new(lp_params()).is_ok());
        assert_eq!(err(DibParams { m: 0, ..base }), ParamError::new("m", 0.0));
        assert_eq!(err(DibParams { m: 17, ..base }).field, "m");
        assert_eq!(
            err(DibParams {
                task_dim: 4,
                ..base
            }),
            ParamError::new("task_dim", 4.0)
        );
        assert_eq!(
            err(DibParams {
                eps_trn: 1.0,
                ..base
            }),
            ParamError::new("eps_trn", 1.0)
        );
        assert_eq!(
            err(DibParams {
                eps_rot: 0.0,
                ..base
            })
            .field,
            "eps_rot"
        );
        assert_eq!(
            err(DibParams {
                t_min: -0.1,
                ..base
            }),
            ParamError::new("t_min", -0.1)
        );
        assert_eq!(
            err(DibParams { t_max: 0.1, ..base }),
            ParamError::new("t_max", 0.1)
        );
        assert_eq!(
            err(DibParams {
                payload_mass: f64::NAN,
                ..base
            })
            .field,
            "payload_mass"
        );
        assert_eq!(
            err(DibParams {
                min_capability: -1.0,
                ..base
            })
            .field,
            "min_capability"
        );
        let e = err(DibParams {
            eps_trn: 1.5,
            ..base
        });
        assert_eq!(e.to_string(), "invalid parameter `eps_trn` = 1.5");
    }
}
