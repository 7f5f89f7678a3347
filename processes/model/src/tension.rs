//! Tension distribution of section 4.3.1 (Eqs. 38-42), solved in the reduced null-space form of
//! Appendix B (Eqs. 50-56).
//!
//! Inputs: the wrench matrix `A = J_R^T N` (Eq. 21: column i = `[n_i; b_i x n_i]`, world frame,
//! wrench about the payload CoM) and the desired payload wrench `w` (forces in N, moments in N m).
//! Output: cable tensions `t` in N; `t_i > 0` pulls the payload along `+n_i`. The problem is
//!
//! ```text
//! min 1/2 |t - t~|^2,  t~ = t_min + alpha (t_max - t_min)   (Eqs. 38-39)
//! s.t. A t = w,  t_min <= t <= t_max                         (Eqs. 40-42)
//! ```
//!
//! using the first `n` rows of `A`/`w` (task dimension: 6 = full pose, 3 = forces only) and the
//! first `m` columns. A pivoted Householder QR of `A^T` gives `t_p = A^+ w` and an orthonormal
//! null-space basis `Q` (Eq. 50; the paper's `N` in Eqs. 51-53 is this `Q`, and the `v` of Eq. 53
//! is 0). Since `t_p` is orthogonal to `null(A)`, `|t - t~|^2 = const + |lambda - Q^T t~|^2`: the
//! QP is the Euclidean projection of `lambda0 = Q^T t~` onto the polytope
//! `t_min - t_p <= Q lambda <= t_max - t_p` (Eqs. 54-56). `m = n`: `t = t_p`; `m - n = 1`: an
//! interval; `m - n >= 2`: the Goldfarb-Idnani dual active-set method with identity Hessian.
//!
//!
//! [`TensionDistributor::solve`] does no heap allocation.

use nalgebra::{SVector, Vector6};

use crate::{MAX_CABLES, WrenchMatrix};

/// Largest task dimension: a full payload wrench.
pub const MAX_TASK_DIM: usize = 6;
/// Cable tensions in N; entries `m..` are zero.
pub type Tensions = SVector<f64, MAX_CABLES>;

/// Largest null-space dimension `m - n` (n >= 1).
const MAX_NULL: usize = MAX_CABLES - 1;
/// A row of `Q` shorter than this fixes that cable's tension at `t_p,i` (it has no null motion).
const ZERO_ROW: f64 = 1e-12;
/// `|z|` below this: the new constraint normal lies in the span of the active ones.
const ZERO_STEP: f64 = 1e-10;
/// Dual step entries above this block the dual step (ratio test).
const ZERO_DUAL: f64 = 1e-13;

/// Parameters of the tension distribution. Bounds are per cable; entries `m..` are ignored.
#[derive(Clone, Debug, PartialEq)]
pub struct TensionParams {
    /// Number of cables, `n..=MAX_CABLES`.
    pub m: usize,
    /// Task dimension (rows of `A` and `w` used), `1..=6`.
    pub n: usize,
    /// Lower tension bounds in N, `0 <= t_min < t_max`.
    pub t_min: [f64; MAX_CABLES],
    /// Upper tension bounds in N.
    pub t_max: [f64; MAX_CABLES],
    /// Eq. 39: 0 aims at `t_min`, 1 at `t_max`, 0.5 (paper) stays furthest from both.
    pub alpha: f64,
    /// Kept from both bounds whenever the task allows (N, `0 <= 2 margin < t_max - t_min`).
    pub margin: f64,
    /// `A` is rank deficient when a pivot of the QR of `A^T` is below `rank_tol` times the first.
    pub rank_tol: f64,
    /// Accepted bound violation in N.
    pub feas_tol: f64,
    /// Iteration cap of the active-set method (each add/drop is one iteration).
    pub max_iter: usize,
}

impl TensionParams {
    /// `m` cables, full 6-D wrench, the same bounds on every cable, `alpha = 0.5`.
    pub fn uniform(m: usize, t_min: f64, t_max: f64) -> Self {
        Self {
            m,
            n: MAX_TASK_DIM,
            t_min: [t_min; MAX_CABLES],
            t_max: [t_max; MAX_CABLES],
            alpha: 0.5,
            margin: 0.0,
            rank_tol: 1e-9,
            feas_tol: 1e-9,
            max_iter: 200,
        }
    }

    /// The paper's setting: `m` cables, 0.1..10 N (section 5), `alpha = 0.5`.
    pub fn paper(m: usize) -> Self {
        Self::uniform(m, 0.1, 10.0)
    }

    /// Same parameters with task dimension `n`.
    pub fn with_task_dim(mut self, n: usize) -> Self {
        self.n = n;
        self
    }

    /// Same parameters with `alpha`.
    pub fn with_alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }

    /// Same parameters with `margin` (N).
    pub fn with_margin(mut self, margin: f64) -> Self {
        self.margin = margin;
        self
    }

    /// Eq. 39 for cable `i`.
    pub fn t_tilde(&self, i: usize) -> f64 {
        self.t_min[i] + self.alpha * (self.t_max[i] - self.t_min[i])
    }

    /// Checks every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), TensionParamError> {
        let bad = |field, index, value: f64, requirement| {
            Err(TensionParamError {
                field,
                index,
                value,
                requirement,
            })
        };
        if !(1..=MAX_TASK_DIM).contains(&self.n) {
            return bad("n", None, self.n as f64, "1 <= n <= 6");
        }
        if !(self.n..=MAX_CABLES).contains(&self.m) {
            return bad("m", None, self.m as f64, "n <= m <= 16");
        }
        for i in 0..self.m {
            let (lo, hi) = (self.t_min[i], self.t_max[i]);
            if !(lo.is_finite() && lo >= 0.0) {
                return bad("t_min", Some(i), lo, "finite and >= 0");
            }
            if !(hi.is_finite() && hi > lo) {
                return bad("t_max", Some(i), hi, "finite and > t_min");
            }
            if !(self.margin >= 0.0 && 2.0 * self.margin < hi - lo) {
                return bad("margin", None, self.margin, "0 <= 2 margin < t_max - t_min");
            }
        }
        if !(0.0..=1.0).contains(&self.alpha) {
            return bad("alpha", None, self.alpha, "0 <= alpha <= 1");
        }
        if !(self.rank_tol > 0.0 && self.rank_tol < 1.0) {
            return bad("rank_tol", None, self.rank_tol, "0 < rank_tol < 1");
        }
        if !(self.feas_tol > 0.0 && self.feas_tol.is_finite()) {
            return bad("feas_tol", None, self.feas_tol, "finite and > 0");
        }
        if self.max_iter == 0 {
            return bad("max_iter", None, 0.0, "> 0");
        }
        Ok(())
    }
}

/// A parameter outside its valid range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid tension parameter {field}{} = {value} (requires {requirement})", at(.index))]
pub struct TensionParamError {
    /// Field name.
    pub field: &'static str,
    /// Cable index for per-cable fields.
    pub index: Option<usize>,
    /// Offending value.
    pub value: f64,
    /// What the value must satisfy.
    pub requirement: &'static str,
}

fn at(index: &Option<usize>) -> String {
    index.map(|i| format!("[{i}]")).unwrap_or_default()
}

/// Why a solve produced no new tensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TensionError {
    /// No tensions within the bounds realise the wrench.
    #[error("wrench infeasible within the tension bounds")]
    Infeasible,
    /// The first `n` rows of `A` have rank `rank < n` (a singular configuration).
    #[error("wrench matrix rank deficient (rank {rank})")]
    RankDeficient {
        /// Numerical rank.
        rank: usize,
    },
    /// The active-set method hit `max_iter`.
    #[error("active-set iteration limit reached")]
    IterationLimit,
    /// Non-finite entries in `A` or `w`.
    #[error("non-finite wrench matrix or wrench")]
    InvalidInput,
    /// The result violated the bounds by more than `2 feas_tol` (a numerical breakdown).
    #[error("numerical breakdown in the tension distribution")]
    Numerical,
}

/// Where the returned tensions come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TensionSource {
    /// Solution of this solve.
    Optimal,
    /// Last valid solution (section 4.3.1: "we keep the last valid vector").
    LastValid,
    /// No valid solution yet: `A^+ w` clipped to the bounds (for a rank-deficient `A`, the
    /// minimum-norm solution of the independent rows picked by the pivoted QR; for non-finite
    /// input, `t~`).
    MinNormClipped,
}

/// Result of [`TensionDistributor::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TensionOutcome {
    /// Tensions to apply, N (entries `m..` zero).
    pub tensions: Tensions,
    /// True if `tensions` solve this problem (`source == Optimal`).
    pub feasible: bool,
    /// Origin of `tensions`.
    pub source: TensionSource,
    /// Failure reason when `feasible` is false.
    pub error: Option<TensionError>,
    /// Solves without a valid solution since construction.
    pub infeasible_count: u64,
    /// Active-set iterations of this solve.
    pub iterations: usize,
}

/// Fixed-size scratch of the QR and of the active-set method.
#[derive(Clone, Debug)]
struct Workspace {
    /// Rows of `A` (columns of `A^T`), overwritten by the Householder vectors and `R`.
    x: [[f64; MAX_CABLES]; MAX_TASK_DIM],
    beta: [f64; MAX_TASK_DIM],
    rdiag: [f64; MAX_TASK_DIM],
    perm: [usize; MAX_TASK_DIM],
    /// `t_p = A^+ w` (Eq. 50).
    tp: [f64; MAX_CABLES],
    tp_valid: bool,
    /// Rows of the null-space basis `Q` (m x d).
    q: [[f64; MAX_NULL]; MAX_CABLES],
    /// Unit constraint normals `q_i / |q_i|` and the bounds on `c_i . lambda`.
    c: [[f64; MAX_NULL]; MAX_CABLES],
    lo: [f64; MAX_CABLES],
    hi: [f64; MAX_CABLES],
    row_used: [bool; MAX_CABLES],
    lambda: [f64; MAX_NULL],
    active: ActiveSet,
}

/// Goldfarb-Idnani state for `G = I`: `J` orthogonal with `J^T N_active = [R; 0]`.
#[derive(Clone, Debug)]
struct ActiveSet {
    /// Columns of `J`.
    j: [[f64; MAX_NULL]; MAX_NULL],
    /// Columns of the upper-triangular `R`.
    r: [[f64; MAX_NULL]; MAX_NULL],
    /// Active constraint ids: `2 i` = lower bound of cable i, `2 i + 1` = upper bound.
    ids: [usize; MAX_NULL],
    /// Multipliers of the active constraints.
    u: [f64; MAX_NULL],
    is_active: [bool; 2 * MAX_CABLES],
    len: usize,
}

impl ActiveSet {
    fn new() -> Self {
        Self {
            j: [[0.0; MAX_NULL]; MAX_NULL],
            r: [[0.0; MAX_NULL]; MAX_NULL],
            ids: [0; MAX_NULL],
            u: [0.0; MAX_NULL],
            is_active: [false; 2 * MAX_CABLES],
            len: 0,
        }
    }

    fn reset(&mut self, d: usize) {
        for (k, col) in self.j.iter_mut().enumerate().take(d) {
            col[..d].fill(0.0);
            col[k] = 1.0;
        }
        self.is_active.fill(false);
        self.len = 0;
    }

    /// Appends constraint `id` with multiplier `u`; `dv = J^T n_id` on entry.
    fn add(&mut self, id: usize, u: f64, dv: &mut [f64; MAX_NULL], d: usize) {
        let q = self.len;
        // Givens rotations fold dv[q+1..d] into dv[q], rotating the columns of J alike.
        for k in (q + 1..d).rev() {
            let (a, b) = (dv[k - 1], dv[k]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cs, sn) = (a / h, b / h);
            dv[k - 1] = h;
            dv[k] = 0.0;
            rotate_pair(&mut self.j, k - 1, cs, sn, d);
        }
        self.r[q][..=q].copy_from_slice(&dv[..=q]);
        self.ids[q] = id;
        self.u[q] = u;
        self.is_active[id] = true;
        self.len += 1;
    }

    /// Removes the active constraint at position `k`, restoring `R` to triangular form.
    fn drop_at(&mut self, k: usize, d: usize) {
        let q = self.len;
        self.is_active[self.ids[k]] = false;
        for c in k..q - 1 {
            self.r[c] = self.r[c + 1];
            self.ids[c] = self.ids[c + 1];
            self.u[c] = self.u[c + 1];
        }
        // R is now upper Hessenberg from column k: zero the subdiagonal.
        for c in k..q - 1 {
            let (a, b) = (self.r[c][c], self.r[c][c + 1]);
            let h = a.hypot(b);
            if h == 0.0 {
                continue;
            }
            let (cs, sn) = (a / h, b / h);
            self.r[c][c] = h;
            self.r[c][c + 1] = 0.0;
            for col in self.r.iter_mut().take(q - 1).skip(c + 1) {
                let (x, y) = (col[c], col[c + 1]);
                col[c] = cs * x + sn * y;
                col[c + 1] = -sn * x + cs * y;
            }
            rotate_pair(&mut self.j, c, cs, sn, d);
        }
        self.len -= 1;
    }
}

/// Columns `k, k+1` of `J` <- `(cs J_k + sn J_k+1, -sn J_k + cs J_k+1)`.
fn rotate_pair(j: &mut [[f64; MAX_NULL]; MAX_NULL], k: usize, cs: f64, sn: f64, d: usize) {
    let (left, right) = j.split_at_mut(k + 1);
    let (a, b) = (&mut left[k], &mut right[0]);
    for r in 0..d {
        let (x, y) = (a[r], b[r]);
        a[r] = cs * x + sn * y;
        b[r] = -sn * x + cs * y;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Workspace {
    fn new() -> Self {
        Self {
            x: [[0.0; MAX_CABLES]; MAX_TASK_DIM],
            beta: [0.0; MAX_TASK_DIM],
            rdiag: [0.0; MAX_TASK_DIM],
            perm: [0; MAX_TASK_DIM],
            tp: [0.0; MAX_CABLES],
            tp_valid: false,
            q: [[0.0; MAX_NULL]; MAX_CABLES],
            c: [[0.0; MAX_NULL]; MAX_CABLES],
            lo: [0.0; MAX_CABLES],
            hi: [0.0; MAX_CABLES],
            row_used: [false; MAX_CABLES],
            lambda: [0.0; MAX_NULL],
            active: ActiveSet::new(),
        }
    }

    /// `v <- H_k v` (Householder reflector k acts on entries `k..m`).
    fn reflect(&self, k: usize, v: &mut [f64; MAX_CABLES], m: usize) {
        let h = &self.x[k];
        let s = self.beta[k] * dot(&h[k..m], &v[k..m]);
        for i in k..m {
            v[i] -= s * h[i];
        }
    }

    /// Pivoted Householder QR of `A^T` (m x n); returns the numerical rank.
    fn factorize(&mut self, a: &WrenchMatrix, m: usize, n: usize, rank_tol: f64) -> usize {
        for k in 0..n {
            for i in 0..m {
                self.x[k][i] = a[(k, i)];
            }
            self.perm[k] = k;
        }
        let mut r00 = 0.0;
        for k in 0..n {
            let mut best = -1.0;
            let mut jb = k;
            for jc in k..n {
                let s = dot(&self.x[jc][k..m], &self.x[jc][k..m]);
                if s > best {
                    best = s;
                    jb = jc;
                }
            }
            self.x.swap(k, jb);
            self.perm.swap(k, jb);
            let norm = best.sqrt();
            if k == 0 {
                r00 = norm;
            }
            if norm == 0.0 || norm <= rank_tol * r00 {
                return k;
            }
            let alpha = if self.x[k][k] >= 0.0 { -norm } else { norm };
            self.x[k][k] -= alpha;
            let vtv = dot(&self.x[k][k..m], &self.x[k][k..m]);
            self.beta[k] = 2.0 / vtv;
            self.rdiag[k] = alpha;
            let (head, tail) = self.x.split_at_mut(k + 1);
            let hk = &head[k];
            for col in tail.iter_mut().take(n - k - 1) {
                let s = self.beta[k] * dot(&hk[k..m], &col[k..m]);
                for i in k..m {
                    col[i] -= s * hk[i];
                }
            }
        }
        n
    }

    /// `t_p = Q_1 R^-T P^T w` from the first `rank` reflectors (the minimum-norm solution of the
    /// first `rank` pivoted rows; `A^+ w` when `rank = n`).
    fn particular(&mut self, w: &Vector6<f64>, m: usize, rank: usize) {
        let mut v = [0.0; MAX_CABLES];
        for k in 0..rank {
            let mut s = w[self.perm[k]];
            for (i, vi) in v.iter().enumerate().take(k) {
                s -= self.x[k][i] * vi;
            }
            v[k] = s / self.rdiag[k];
        }
        for k in (0..rank).rev() {
            self.reflect(k, &mut v, m);
        }
        self.tp = v;
        self.tp_valid = v[..m].iter().all(|x| x.is_finite());
    }

    /// Rows of the null-space basis: columns `n..m` of `H_0 ... H_(n-1)`.
    fn null_space(&mut self, m: usize, n: usize) {
        for col in n..m {
            let mut e = [0.0; MAX_CABLES];
            e[col] = 1.0;
            for k in (0..n).rev() {
                self.reflect(k, &mut e, m);
            }
            for (i, ei) in e.iter().enumerate().take(m) {
                self.q[i][col - n] = *ei;
            }
        }
    }

    /// Goldfarb-Idnani on `min 1/2 |lambda - lambda0|^2` s.t. `lo_i <= c_i . lambda <= hi_i`
    /// (rows with `row_used`). Starts from `self.lambda = lambda0`; returns the iteration count.
    fn project(
        &mut self,
        m: usize,
        d: usize,
        tol: f64,
        max_iter: usize,
    ) -> Result<usize, TensionError> {
        self.active.reset(d);
        let mut iters = 0;
        loop {
            // Most violated constraint.
            let mut best = -tol;
            let mut pick = None;
            for i in 0..m {
                if !self.row_used[i] {
                    continue;
                }
                let cl = dot(&self.c[i][..d], &self.lambda[..d]);
                let (s_lo, s_hi) = (cl - self.lo[i], self.hi[i] - cl);
                if s_lo < best && !self.active.is_active[2 * i] {
                    best = s_lo;
                    pick = Some(2 * i);
                }
                if s_hi < best && !self.active.is_active[2 * i + 1] {
                    best = s_hi;
                    pick = Some(2 * i + 1);
                }
            }
            let Some(p) = pick else {
                return Ok(iters);
            };
            let row = p / 2;
            let sign = if p % 2 == 0 { 1.0 } else { -1.0 };
            let mut np = [0.0; MAX_NULL];
            for (nk, ck) in np.iter_mut().zip(&self.c[row][..d]) {
                *nk = sign * ck;
            }
            let bp = if p % 2 == 0 {
                self.lo[row]
            } else {
                -self.hi[row]
            };
            let mut s_p = best;
            let mut u_plus = 0.0;
            loop {
                iters += 1;
                if iters > max_iter {
                    return Err(TensionError::IterationLimit);
                }
                let q = self.active.len;
                let mut dv = [0.0; MAX_NULL];
                for (k, dk) in dv.iter_mut().enumerate().take(d) {
                    *dk = dot(&self.active.j[k][..d], &np[..d]);
                }
                // Primal step direction z = J2 J2^T n_p, |z|^2 = |dv[q..]|^2.
                let zz = dot(&dv[q..d], &dv[q..d]);
                // Dual step direction r = R^-1 J1^T n_p.
                let mut r = [0.0; MAX_NULL];
                for i in (0..q).rev() {
                    let tail: f64 = (i + 1..q).map(|k| self.active.r[k][i] * r[k]).sum();
                    r[i] = (dv[i] - tail) / self.active.r[i][i];
                }
                // Partial (dual) step length: first active multiplier to reach zero.
                let mut t1 = f64::INFINITY;
                let mut k_drop = 0;
                for (i, (ri, ui)) in r[..q].iter().zip(&self.active.u[..q]).enumerate() {
                    if *ri > ZERO_DUAL && ui / ri < t1 {
                        t1 = ui / ri;
                        k_drop = i;
                    }
                }
                // Full (primal) step length: makes constraint p active.
                let t2 = if zz > ZERO_STEP * ZERO_STEP {
                    -s_p / zz
                } else {
                    f64::INFINITY
                };
                if t1.is_infinite() && t2.is_infinite() {
                    // n_p is a non-positive combination of active normals: empty polytope.
                    return Err(TensionError::Infeasible);
                }
                let t = t1.min(t2);
                if t2.is_finite() {
                    for (k, dk) in dv.iter().enumerate().take(d).skip(q) {
                        let jk = &self.active.j[k];
                        for (l, jl) in self.lambda.iter_mut().zip(&jk[..d]) {
                            *l += t * dk * jl;
                        }
                    }
                }
                for (ui, ri) in self.active.u[..q].iter_mut().zip(&r[..q]) {
                    *ui -= t * ri;
                }
                u_plus += t;
                if t2 <= t1 {
                    self.active.add(p, u_plus, &mut dv, d);
                    break;
                }
                self.active.u[k_drop] = 0.0;
                self.active.drop_at(k_drop, d);
                s_p = dot(&np[..d], &self.lambda[..d]) - bp;
            }
        }
    }
}

/// Exact tension distribution (Eqs. 38-42) with the fallback of section 4.3.1.
#[derive(Clone, Debug)]
pub struct TensionDistributor {
    params: TensionParams,
    t_tilde: [f64; MAX_CABLES],
    ws: Workspace,
    last_valid: Option<Tensions>,
    infeasible_count: u64,
    last_iterations: usize,
}

impl TensionDistributor {
    /// Validates `params` and allocates nothing afterwards.
    pub fn new(params: TensionParams) -> Result<Self, TensionParamError> {
        params.validate()?;
        let mut t_tilde = [0.0; MAX_CABLES];
        for (i, tt) in t_tilde.iter_mut().enumerate().take(params.m) {
            *tt = params.t_tilde(i);
        }
        Ok(Self {
            params,
            t_tilde,
            ws: Workspace::new(),
            last_valid: None,
            infeasible_count: 0,
            last_iterations: 0,
        })
    }

    /// Parameters in use.
    pub fn params(&self) -> &TensionParams {
        &self.params
    }

    /// Solves without a valid solution since construction.
    pub fn infeasible_count(&self) -> u64 {
        self.infeasible_count
    }

    /// Last valid tensions, if any.
    pub fn last_valid(&self) -> Option<&Tensions> {
        self.last_valid.as_ref()
    }

    /// Active-set iterations of the last solve.
    pub fn last_iterations(&self) -> usize {
        self.last_iterations
    }

    /// Solves Eqs. 38-42; on failure returns the last valid tensions (or, before the first valid
    /// solution, the minimum-norm solution clipped to the bounds) and counts the failure.
    pub fn solve(&mut self, a: &WrenchMatrix, w: &Vector6<f64>) -> TensionOutcome {
        match self.solve_exact(a, w) {
            Ok(t) => {
                self.last_valid = Some(t);
                TensionOutcome {
                    tensions: t,
                    feasible: true,
                    source: TensionSource::Optimal,
                    error: None,
                    infeasible_count: self.infeasible_count,
                    iterations: self.last_iterations,
                }
            }
            Err(e) => {
                self.infeasible_count += 1;
                let (tensions, source) = match self.last_valid {
                    Some(t) => (t, TensionSource::LastValid),
                    None => (self.min_norm_clipped(), TensionSource::MinNormClipped),
                };
                TensionOutcome {
                    tensions,
                    feasible: false,
                    source,
                    error: Some(e),
                    infeasible_count: self.infeasible_count,
                    iterations: self.last_iterations,
                }
            }
        }
    }

    /// Solves Eqs. 38-42 without fallback or bookkeeping.
    pub fn solve_exact(
        &mut self,
        a: &WrenchMatrix,
        w: &Vector6<f64>,
    ) -> Result<Tensions, TensionError> {
        let TensionParams { m, n, rank_tol, .. } = self.params;
        self.last_iterations = 0;
        self.ws.tp_valid = false;
        let finite = (0..m).all(|i| (0..n).all(|k| a[(k, i)].is_finite()))
            && (0..n).all(|k| w[k].is_finite());
        if !finite {
            return Err(TensionError::InvalidInput);
        }
        let rank = self.ws.factorize(a, m, n, rank_tol);
        self.ws.particular(w, m, rank);
        if rank < n {
            return Err(TensionError::RankDeficient { rank });
        }
        if m > n {
            // The null space depends on A alone: once for both bound sets below.
            self.ws.null_space(m, n);
        }
        let margin = self.params.margin;
        if margin > 0.0
            && let Ok(t) = self.solve_within(margin)
        {
            return Ok(t);
        }
        self.solve_within(0.0)
    }

    /// The projection (Eqs. 54-56) within the bounds narrowed by `margin` on both sides, on
    /// the factorization and null space of the current `A` and `w`.
    fn solve_within(&mut self, margin: f64) -> Result<Tensions, TensionError> {
        let TensionParams {
            m,
            n,
            feas_tol,
            max_iter,
            ..
        } = self.params;
        let d = m - n;
        let t_min: [f64; MAX_CABLES] = core::array::from_fn(|i| self.params.t_min[i] + margin);
        let t_max: [f64; MAX_CABLES] = core::array::from_fn(|i| self.params.t_max[i] - margin);
        if d == 0 {
            // Unique solution t = A^-1 w.
            let tp = &self.ws.tp;
            // Negated test: a NaN/inf from overflow counts as out of bounds.
            if !(0..m).all(|i| tp[i] >= t_min[i] - feas_tol && tp[i] <= t_max[i] + feas_tol) {
                return Err(TensionError::Infeasible);
            }
            return Ok(Tensions::from_fn(|i, _| if i < m { tp[i] } else { 0.0 }));
        }
        let ws = &mut self.ws;
        // lambda0 = Q^T t~ and the normalised rows of Eqs. 52-53 (Eqs. 55-56).
        for k in 0..d {
            ws.lambda[k] = (0..m).map(|i| ws.q[i][k] * self.t_tilde[i]).sum();
        }
        for i in 0..m {
            let norm = dot(&ws.q[i][..d], &ws.q[i][..d]).sqrt();
            let (l, u) = (t_min[i] - ws.tp[i], t_max[i] - ws.tp[i]);
            if norm <= ZERO_ROW {
                // t_i = t_p,i whatever lambda is.
                if !(l <= feas_tol && u >= -feas_tol) {
                    return Err(TensionError::Infeasible);
                }
                ws.row_used[i] = false;
                continue;
            }
            ws.row_used[i] = true;
            for k in 0..d {
                ws.c[i][k] = ws.q[i][k] / norm;
            }
            ws.lo[i] = l / norm;
            ws.hi[i] = u / norm;
        }
        if d == 1 {
            // Closed form: lambda in the intersection of m intervals.
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in (0..m).filter(|&i| ws.row_used[i]) {
                let (a_i, b_i) = if ws.c[i][0] > 0.0 {
                    (ws.lo[i], ws.hi[i])
                } else {
                    (-ws.hi[i], -ws.lo[i])
                };
                lo = lo.max(a_i);
                hi = hi.min(b_i);
            }
            if lo > hi + feas_tol {
                return Err(TensionError::Infeasible);
            }
            // max/min rather than clamp: no panic on an inverted or non-finite interval.
            ws.lambda[0] = if lo > hi {
                0.5 * (lo + hi)
            } else {
                ws.lambda[0].max(lo).min(hi)
            };
        } else {
            self.last_iterations += ws.project(m, d, feas_tol, max_iter)?;
        }
        // Eq. 50: t = t_p + Q lambda.
        let mut t = Tensions::zeros();
        for i in 0..m {
            t[i] = ws.tp[i] + dot(&ws.q[i][..d], &ws.lambda[..d]);
            if !(t[i] >= t_min[i] - 2.0 * feas_tol && t[i] <= t_max[i] + 2.0 * feas_tol) {
                return Err(TensionError::Numerical);
            }
        }
        Ok(t)
    }

    /// Fallback before any valid solution: `t_p` clipped to the bounds (`t~` if none or not
    /// finite).
    fn min_norm_clipped(&self) -> Tensions {
        let p = &self.params;
        Tensions::from_fn(|i, _| match i {
            i if i >= p.m => 0.0,
            i if self.ws.tp_valid => self.ws.tp[i].clamp(p.t_min[i], p.t_max[i]),
            i => self.t_tilde[i],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    const G: f64 = 9.81;
    const PAYLOAD_MASS: f64 = 1.5;

    fn unit(elevation: f64, azimuth: f64) -> Vector3<f64> {
        Vector3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        )
    }

    /// Eq. 21 from attachment points and cable directions.
    fn wrench_matrix(b: &[Vector3<f64>], n: &[Vector3<f64>]) -> WrenchMatrix {
        let mut a = WrenchMatrix::zeros();
        for (i, (bi, ni)) in b.iter().zip(n).enumerate() {
            a.fixed_view_mut::<3, 1>(0, i).copy_from(ni);
            a.fixed_view_mut::<3, 1>(3, i).copy_from(&bi.cross(ni));
        }
        a
    }

    /// 8 cables, two per top corner of a 0.6 x 0.6 x 0.2 m box, azimuths corner +- 20 deg,
    /// elevation 40 deg: the configuration is invariant under the dihedral group D4.
    fn symmetric_eight() -> WrenchMatrix {
        let mut b = Vec::new();
        let mut n = Vec::new();
        for c in 0..4 {
            let phi = (45.0 + 90.0 * c as f64).to_radians();
            let corner = Vector3::new(
                0.3 * 2f64.sqrt() * phi.cos(),
                0.3 * 2f64.sqrt() * phi.sin(),
                0.1,
            );
            for s in [-1.0, 1.0] {
                b.push(corner);
                n.push(unit(40f64.to_radians(), phi + s * 20f64.to_radians()));
            }
        }
        wrench_matrix(&b, &n)
    }

    fn hover() -> Vector6<f64> {
        Vector6::new(0.0, 0.0, PAYLOAD_MASS * G, 0.0, 0.0, 0.0)
    }

    fn residual(a: &WrenchMatrix, t: &Tensions, w: &Vector6<f64>, n: usize) -> f64 {
        let r = a * t - w;
        r.rows(0, n).amax()
    }

    #[test]
    fn tension_symmetric_hover_equal_tensions() {
        let a = symmetric_eight();
        let mut dist = TensionDistributor::new(TensionParams::paper(8)).unwrap();
        let out = dist.solve(&a, &hover());
        assert!(out.feasible, "{out:?}");
        // Vertical balance: 8 t sin(40 deg) = m g.
        let expected = PAYLOAD_MASS * G / (8.0 * 40f64.to_radians().sin());
        for i in 0..8 {
            assert!(
                (out.tensions[i] - expected).abs() < 1e-12,
                "t[{i}] = {}",
                out.tensions[i]
            );
        }
        assert!((expected - 2.861_56).abs() < 1e-5);
        assert!(residual(&a, &out.tensions, &hover(), 6) < 1e-12);
        assert_eq!(out.tensions.rows(8, 8).amax(), 0.0);
    }

    #[test]
    fn tension_interior_optimum_is_the_equality_projection() {
        // No bound active: t = t~ + A^+ (w - A t~).
        let a = symmetric_eight();
        let w = Vector6::new(1.0, -0.5, 16.0, 0.05, -0.1, 0.08);
        let mut dist = TensionDistributor::new(TensionParams::paper(8)).unwrap();
        let t = dist.solve_exact(&a, &w).unwrap();
        let a8 = a.columns(0, 8).into_owned();
        let tt = nalgebra::DVector::from_element(8, 5.05);
        let pinv = a8.clone().pseudo_inverse(1e-12).unwrap();
        let expected = &tt + pinv * (w - &a8 * &tt);
        assert!(expected.min() > 0.1 && expected.max() < 10.0);
        for i in 0..8 {
            assert!((t[i] - expected[i]).abs() < 1e-10);
        }
    }

    /// Forces only (n = 3), cables (+-c, 0, s), (0, +-c, s): null space (1, 1, -1, -1) / 2.
    fn four_cable_forces() -> WrenchMatrix {
        let e = 40f64.to_radians();
        let b = [Vector3::zeros(); 4];
        let n = [
            unit(e, 0.0),
            unit(e, core::f64::consts::PI),
            unit(e, 0.5 * core::f64::consts::PI),
            unit(e, -0.5 * core::f64::consts::PI),
        ];
        wrench_matrix(&b, &n)
    }

    #[test]
    fn tension_lower_bound_active_closed_form() {
        // Without bounds t = (7, -1, 3, 3); the projection onto t_2 >= 0.1 moves along the null
        // vector by 2.2: t = (8.1, 0.1, 1.9, 1.9).
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let a = four_cable_forces();
        let w = Vector6::new(8.0 * c, 0.0, 12.0 * s, 0.0, 0.0, 0.0);
        let mut dist = TensionDistributor::new(TensionParams::paper(4).with_task_dim(3)).unwrap();
        let t = dist.solve_exact(&a, &w).unwrap();
        let expected = [8.1, 0.1, 1.9, 1.9];
        for i in 0..4 {
            assert!((t[i] - expected[i]).abs() < 1e-12, "t = {t:?}");
        }
        assert!(residual(&a, &t, &w, 3) < 1e-12);
    }

    #[test]
    fn tension_margin_keeps_the_cable_off_its_bound_when_the_task_allows() {
        // The case above with a 0.5 N margin: t_2 >= 0.6 moves along the null vector by 2.7:
        // t = (8.6, 0.6, 1.4, 1.4), still A t = w.
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let a = four_cable_forces();
        let w = Vector6::new(8.0 * c, 0.0, 12.0 * s, 0.0, 0.0, 0.0);
        let params = TensionParams::paper(4).with_task_dim(3).with_margin(0.5);
        let mut dist = TensionDistributor::new(params).unwrap();
        let t = dist.solve_exact(&a, &w).unwrap();
        let expected = [8.6, 0.6, 1.4, 1.4];
        for i in 0..4 {
            assert!((t[i] - expected[i]).abs() < 1e-12, "t = {t:?}");
        }
        assert!(residual(&a, &t, &w, 3) < 1e-12);
        // Where the margin cannot be kept, the bounds apply: w = (8 c, 0, 9.2 s) gives
        // t = (t_2 + 8, t_2, 0.6 - t_2, 0.6 - t_2), unbounded optimum t_2 = -1.7; t_2 >= 0.6
        // and 0.6 - t_2 >= 0.6 cannot both hold, so t_2 in [0.1, 0.5]: t = (8.1, 0.1, 0.5, 0.5).
        let w = Vector6::new(8.0 * c, 0.0, 9.2 * s, 0.0, 0.0, 0.0);
        let t = dist.solve_exact(&a, &w).unwrap();
        let expected = [8.1, 0.1, 0.5, 0.5];
        for i in 0..4 {
            assert!((t[i] - expected[i]).abs() < 1e-12, "t = {t:?}");
        }
        // Interior solutions are untouched by the margin.
        let w = Vector6::new(0.0, 0.0, 16.0 * s, 0.0, 0.0, 0.0);
        let with = dist.solve_exact(&a, &w).unwrap();
        let mut plain = TensionDistributor::new(TensionParams::paper(4).with_task_dim(3)).unwrap();
        assert_eq!(with, plain.solve_exact(&a, &w).unwrap());
        let bad = TensionParams::paper(4)
            .with_task_dim(3)
            .with_margin(5.0)
            .validate()
            .unwrap_err();
        assert_eq!(bad.field, "margin");
    }

    #[test]
    fn tension_upper_bound_active_and_infeasible_closed_form() {
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let a = four_cable_forces();
        let params = TensionParams::paper(4).with_task_dim(3);
        let mut dist = TensionDistributor::new(params).unwrap();
        // Unbounded optimum (10.5, 1.5, 6, 6): t_1 <= 10 moves by -0.5 (1, 1, -1, -1).
        let w = Vector6::new(9.0 * c, 0.0, 24.0 * s, 0.0, 0.0, 0.0);
        let t = dist.solve_exact(&a, &w).unwrap();
        let expected = [10.0, 1.0, 6.5, 6.5];
        for i in 0..4 {
            assert!((t[i] - expected[i]).abs() < 1e-12, "t = {t:?}");
        }
        // Unbounded optimum (12, 0, 6, 6): t_1 <= 10 needs mu <= -2, t_2 >= 0.1 needs mu >= 0.1.
        let w = Vector6::new(12.0 * c, 0.0, 24.0 * s, 0.0, 0.0, 0.0);
        assert_eq!(dist.solve_exact(&a, &w), Err(TensionError::Infeasible));
    }

    /// Water filling for n = 1: t_i = clamp(t~ + mu a_i) with a^T t(mu) = w_0 (bisection).
    fn water_filling(a: &[f64], w0: f64, lo: f64, hi: f64, tt: f64) -> Option<Vec<f64>> {
        let t_of = |mu: f64| {
            a.iter()
                .map(|ai| (tt + mu * ai).clamp(lo, hi))
                .collect::<Vec<_>>()
        };
        let f = |mu: f64| t_of(mu).iter().zip(a).map(|(t, ai)| t * ai).sum::<f64>() - w0;
        let (mut l, mut h) = (-1e6, 1e6);
        if f(l) > 0.0 || f(h) < 0.0 {
            return None;
        }
        for _ in 0..200 {
            let mid = 0.5 * (l + h);
            if f(mid) < 0.0 {
                l = mid;
            } else {
                h = mid;
            }
        }
        Some(t_of(0.5 * (l + h)))
    }

    #[test]
    fn tension_single_row_matches_water_filling() {
        // n = 1 exercises the active-set method up to m - n = 15 with many active bounds.
        let mut seed = 0x2545_f491_u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        for m in [3, 5, 9, 16] {
            let mut dist =
                TensionDistributor::new(TensionParams::paper(m).with_task_dim(1)).unwrap();
            for _ in 0..200 {
                let mut a = WrenchMatrix::zeros();
                let mut row = vec![0.0; m];
                for (i, r) in row.iter_mut().enumerate() {
                    *r = 2.0 * next() - 0.6;
                    a[(0, i)] = *r;
                    a[(1, i)] = 5.0; // ignored rows
                }
                let w0 = 60.0 * (next() - 0.3);
                let w = Vector6::new(w0, 1.0, 2.0, 3.0, 4.0, 5.0);
                match (
                    water_filling(&row, w0, 0.1, 10.0, 5.05),
                    dist.solve_exact(&a, &w),
                ) {
                    (Some(exp), Ok(t)) => {
                        for i in 0..m {
                            assert!(
                                (t[i] - exp[i]).abs() < 1e-8,
                                "m {m}: {} vs {}",
                                t[i],
                                exp[i]
                            );
                        }
                        assert!(residual(&a, &t, &w, 1) < 1e-10);
                        checked += 1;
                    }
                    (None, Err(TensionError::Infeasible)) => {}
                    (e, t) => panic!("m {m}: water filling {e:?}, solver {t:?}"),
                }
            }
        }
        assert!(checked > 400, "{checked}");
    }

    #[test]
    fn tension_infeasible_keeps_last_valid_and_counts() {
        let a = symmetric_eight();
        let mut dist = TensionDistributor::new(TensionParams::paper(8)).unwrap();
        let first = dist.solve(&a, &hover());
        assert!(first.feasible);
        assert_eq!(first.infeasible_count, 0);
        // 200 N upward exceeds 8 * 10 N * sin(40 deg) = 51.4 N.
        let heavy = Vector6::new(0.0, 0.0, 200.0, 0.0, 0.0, 0.0);
        let out = dist.solve(&a, &heavy);
        assert!(!out.feasible);
        assert_eq!(out.error, Some(TensionError::Infeasible));
        assert_eq!(out.source, TensionSource::LastValid);
        assert_eq!(out.tensions, first.tensions);
        assert_eq!(out.infeasible_count, 1);
        let out = dist.solve(&a, &heavy);
        assert_eq!(out.infeasible_count, 2);
        assert_eq!(out.tensions, first.tensions);
        let w = Vector6::new(0.5, 0.0, 20.0, 0.0, 0.0, 0.0);
        let fresh = dist.solve(&a, &w);
        assert!(fresh.feasible);
        assert_eq!(fresh.infeasible_count, 2);
        assert!(residual(&a, &fresh.tensions, &w, 6) < 1e-12);
        assert_eq!(dist.last_valid(), Some(&fresh.tensions));
    }

    #[test]
    fn tension_first_failure_falls_back_to_clipped_min_norm() {
        let a = symmetric_eight();
        let mut dist = TensionDistributor::new(TensionParams::paper(8)).unwrap();
        // A^+ w is symmetric: 200 / (8 sin 40 deg) = 38.9 N per cable, clipped to 10 N.
        let out = dist.solve(&a, &Vector6::new(0.0, 0.0, 200.0, 0.0, 0.0, 0.0));
        assert_eq!(out.source, TensionSource::MinNormClipped);
        assert_eq!(out.infeasible_count, 1);
        for i in 0..8 {
            assert_eq!(out.tensions[i], 10.0);
        }
        // A downward pull needs negative tensions: clipped to 0.1 N.
        let out = dist.solve(&a, &Vector6::new(0.0, 0.0, -5.0, 0.0, 0.0, 0.0));
        assert_eq!(out.source, TensionSource::MinNormClipped);
        for i in 0..8 {
            assert_eq!(out.tensions[i], 0.1);
        }
        // Non-finite input with no valid solution yet: t~.
        let out = dist.solve(&a, &Vector6::new(f64::NAN, 0.0, 15.0, 0.0, 0.0, 0.0));
        assert_eq!(out.error, Some(TensionError::InvalidInput));
        assert!((out.tensions[0] - 5.05).abs() < 1e-15);
        assert_eq!(out.infeasible_count, 3);
    }

    #[test]
    fn tension_overflowing_input_is_rejected_without_garbage() {
        let a = symmetric_eight() * 1e200;
        let w = Vector6::new(1e300, -1e300, 1e300, 0.0, 0.0, 1e300);
        for m in [6, 7, 8] {
            let mut dist = TensionDistributor::new(TensionParams::paper(m)).unwrap();
            let out = dist.solve(&a, &w);
            assert!(!out.feasible, "m {m}: {out:?}");
            assert!(out.tensions.iter().all(|t| t.is_finite()), "m {m}: {out:?}");
            assert!((0..m).all(|i| (0.1..=10.0).contains(&out.tensions[i])));
        }
    }

    #[test]
    fn tension_rank_deficient_is_an_error() {
        // Radial cables from a circle at one elevation: all lines of action meet on the z axis, so
        // no moment about that point is possible and the rank is 3.
        let b: Vec<_> = (0..8)
            .map(|i| 0.3 * unit(0.0, i as f64 * 0.25 * core::f64::consts::PI))
            .collect();
        let n: Vec<_> = (0..8)
            .map(|i| unit(0.7, i as f64 * 0.25 * core::f64::consts::PI))
            .collect();
        let a = wrench_matrix(&b, &n);
        let mut dist = TensionDistributor::new(TensionParams::paper(8)).unwrap();
        assert_eq!(
            dist.solve_exact(&a, &hover()),
            Err(TensionError::RankDeficient { rank: 3 })
        );
        let out = dist.solve(&a, &hover());
        assert_eq!(out.source, TensionSource::MinNormClipped);
        // The moment rows are multiples of the force rows: the fallback still meets all six.
        assert!(residual(&a, &out.tensions, &hover(), 6) < 1e-12);
        // All cables parallel: rank 1 for the force rows.
        let a = wrench_matrix(&[Vector3::zeros(); 4], &[Vector3::z(); 4]);
        let mut dist = TensionDistributor::new(TensionParams::paper(4).with_task_dim(3)).unwrap();
        assert_eq!(
            dist.solve_exact(&a, &hover()),
            Err(TensionError::RankDeficient { rank: 1 })
        );
        assert_eq!(
            dist.solve_exact(&WrenchMatrix::zeros(), &hover()),
            Err(TensionError::RankDeficient { rank: 0 })
        );
    }

    #[test]
    fn tension_square_system_is_unique_solution() {
        let a = symmetric_eight();
        let mut a6 = WrenchMatrix::zeros();
        a6.columns_mut(0, 6).copy_from(&a.columns(0, 6));
        let mut dist = TensionDistributor::new(TensionParams::paper(6)).unwrap();
        let t_true = Tensions::from_fn(|i, _| if i < 6 { 1.0 + 0.7 * i as f64 } else { 0.0 });
        let t = dist.solve_exact(&a6, &(a6 * t_true)).unwrap();
        assert!((t - t_true).amax() < 1e-12);
        let t_bad = Tensions::from_fn(|i, _| if i < 6 { 1.0 - 0.3 * i as f64 } else { 0.0 });
        assert_eq!(
            dist.solve_exact(&a6, &(a6 * t_bad)),
            Err(TensionError::Infeasible)
        );
    }

    #[test]
    fn tension_params_are_validated() {
        let err = |p: TensionParams| TensionDistributor::new(p).unwrap_err();
        assert_eq!(err(TensionParams::paper(5)).field, "m");
        assert_eq!(err(TensionParams::paper(17)).field, "m");
        assert_eq!(err(TensionParams::paper(8).with_task_dim(0)).field, "n");
        assert_eq!(err(TensionParams::paper(8).with_alpha(1.5)).field, "alpha");
        assert_eq!(err(TensionParams::uniform(8, 5.0, 5.0)).field, "t_max");
        let e = err(TensionParams::uniform(8, -0.1, 5.0));
        assert_eq!((e.field, e.index), ("t_min", Some(0)));
        assert!(e.to_string().contains("t_min[0] = -0.1"));
        let mut p = TensionParams::paper(8);
        p.t_max[3] = f64::NAN;
        assert_eq!(err(p).index, Some(3));
        assert!(TensionDistributor::new(TensionParams::paper(4).with_task_dim(3)).is_ok());
    }
}
