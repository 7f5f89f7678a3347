//! Tension distribution of section 4.3.1 (Eqs. 38-42): the exact solver
//! [`TensionDistributor`] (pure, shared with the plant's initial trim through `acts-model`) and
//! [`ClarabelTension`], an interior-point reference (allocates) for cross-checks and benchmarks
//! only.
//!
//! Tensions in N, `t_i > 0` pulls the payload along `+n_i`; the wrench matrix `A = J_R^T N`
//! (Eq. 21) is in the world frame, the wrench about the payload CoM.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::Vector6;

pub use acts_model::tension::{
    MAX_TASK_DIM, TensionDistributor, TensionError, TensionOutcome, TensionParamError,
    TensionParams, TensionSource, Tensions,
};
/// Cable capacity and the 6 x 16 wrench matrix (Eq. 21, first `m` columns used) of the model.
pub use acts_model::{MAX_CABLES, WrenchMatrix};

/// Verdict of the reference solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceVerdict {
    /// `Solved`.
    Solved,
    /// `PrimalInfeasible` or `AlmostPrimalInfeasible`.
    Infeasible,
    /// Any other clarabel status.
    Inconclusive,
}

/// Result of [`ClarabelTension::solve`].
#[derive(Clone, Debug)]
pub struct ReferenceOutcome {
    /// Clarabel status.
    pub status: SolverStatus,
    /// Primal solution (meaningful when solved), entries `m..` zero.
    pub tensions: Tensions,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl ReferenceOutcome {
    /// Maps the clarabel status to solved / infeasible / inconclusive.
    pub fn verdict(&self) -> ReferenceVerdict {
        match self.status {
            SolverStatus::Solved => ReferenceVerdict::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                ReferenceVerdict::Infeasible
            }
            _ => ReferenceVerdict::Inconclusive,
        }
    }
}

/// Default gap/feasibility tolerance of [`ClarabelTension`]. At 1e-10 clarabel stops up to ~4e-9
/// above the optimal objective in rare cases, i.e. tensions off by up to ~2e-5 N; 1e-12 keeps them
/// within ~1e-7 N of the exact solution.
pub const REFERENCE_TOL: f64 = 1e-12;

fn reference_settings(eps: f64) -> Result<DefaultSettings<f64>, TensionParamError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(eps)
        .tol_gap_rel(eps)
        .tol_feas(eps)
        .max_iter(200)
        .build()
        .map_err(|_| TensionParamError {
            field: "eps",
            index: None,
            value: eps,
            requirement: "a valid clarabel tolerance",
        })
}

/// Interior-point reference for Eqs. 38-42 (clarabel, tolerances [`REFERENCE_TOL`]). Allocates:
/// for cross-checks and benchmarks only. Built on the first call, then updated in place with
/// `update_A`/`update_b` (presolve off, explicit zeros kept; the equilibration of the first
/// problem is reused), unless built per call. Clarabel gives up (`MaxIterations`,
/// `InsufficientProgress`) on rare well-posed instances: treat `Inconclusive` explicitly.
pub struct ClarabelTension {
    m: usize,
    n: usize,
    q: Vec<f64>,
    b: Vec<f64>,
    nzval: Vec<f64>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
    rebuild_each_call: bool,
}

impl ClarabelTension {
    /// Reference solver for `params` (validated).
    pub fn new(params: &TensionParams) -> Result<Self, TensionParamError> {
        params.validate()?;
        let (m, n) = (params.m, params.n);
        let settings = reference_settings(REFERENCE_TOL)?;
        // Rows: A t = w (zero cone), t_max - t >= 0, t - t_min >= 0 (nonnegative cone).
        let mut b = vec![0.0; n + 2 * m];
        for i in 0..m {
            b[n + i] = params.t_max[i];
            b[n + m + i] = -params.t_min[i];
        }
        Ok(Self {
            m,
            n,
            q: (0..m).map(|i| -params.t_tilde(i)).collect(),
            b,
            nzval: vec![0.0; m * (n + 2)],
            settings,
            solver: None,
            rebuild_each_call: false,
        })
    }

    /// Same solver with clarabel's gap and feasibility tolerances set to `eps`.
    pub fn with_tolerance(mut self, eps: f64) -> Result<Self, TensionParamError> {
        self.settings = reference_settings(eps)?;
        self.solver = None;
        Ok(self)
    }

    /// Rebuild the clarabel solver on every call instead of updating it.
    pub fn rebuild_each_call(mut self, on: bool) -> Self {
        self.rebuild_each_call = on;
        self
    }

    fn build(&self) -> Option<DefaultSolver<f64>> {
        let (m, n) = (self.m, self.n);
        let colptr = (0..=m).map(|i| i * (n + 2)).collect();
        let rowval = (0..m)
            .flat_map(|i| (0..n).chain([n + i, n + m + i]))
            .collect();
        let a = CscMatrix::new(n + 2 * m, m, colptr, rowval, self.nzval.clone());
        let p = CscMatrix::identity(m);
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(n), NonnegativeConeT(2 * m)];
        DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, self.settings.clone()).ok()
    }

    /// Solves Eqs. 38-42 for the first `m` columns / `n` rows of `a` and `w`.
    pub fn solve(&mut self, a: &WrenchMatrix, w: &Vector6<f64>) -> ReferenceOutcome {
        let (m, n) = (self.m, self.n);
        for i in 0..m {
            let col = &mut self.nzval[i * (n + 2)..(i + 1) * (n + 2)];
            for k in 0..n {
                col[k] = a[(k, i)];
            }
            col[n] = 1.0;
            col[n + 1] = -1.0;
        }
        self.b[..n].copy_from_slice(&w.as_slice()[..n]);
        let updated = match (&mut self.solver, self.rebuild_each_call) {
            (Some(s), false) => s.update_A(&self.nzval).is_ok() && s.update_b(&self.b).is_ok(),
            _ => false,
        };
        if !updated {
            self.solver = self.build();
        }
        let Some(solver) = self.solver.as_mut() else {
            return ReferenceOutcome {
                status: SolverStatus::NumericalError,
                tensions: Tensions::zeros(),
                iterations: 0,
            };
        };
        solver.solve();
        let x = &solver.solution.x;
        ReferenceOutcome {
            status: solver.solution.status,
            tensions: Tensions::from_fn(|i, _| if i < m { x[i] } else { 0.0 }),
            iterations: solver.solution.iterations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn unit(elevation: f64, azimuth: f64) -> Vector3<f64> {
        Vector3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        )
    }

    #[test]
    fn reference_agrees_on_the_lower_bound_closed_form() {
        // Forces only, cables (+-c, 0, s), (0, +-c, s); exact answer (8.1, 0.1, 1.9, 1.9).
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let e = 40f64.to_radians();
        let mut a = WrenchMatrix::zeros();
        for (i, az) in [0.0, 1.0, 0.5, -0.5].iter().enumerate() {
            a.fixed_view_mut::<3, 1>(0, i)
                .copy_from(&unit(e, az * core::f64::consts::PI));
        }
        let w = Vector6::new(8.0 * c, 0.0, 12.0 * s, 0.0, 0.0, 0.0);
        let mut dist = TensionDistributor::new(TensionParams::paper(4).with_task_dim(3)).unwrap();
        let t = dist.solve_exact(&a, &w).unwrap();
        let r = ClarabelTension::new(&TensionParams::paper(4).with_task_dim(3))
            .unwrap()
            .solve(&a, &w);
        assert_eq!(r.verdict(), ReferenceVerdict::Solved);
        assert!((r.tensions - t).amax() < 1e-6);
    }
}
