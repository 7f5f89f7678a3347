//! Cross-check of the exact tension distribution against clarabel on random configurations.

mod tension_support;

use acts_controller::tension::{
    ClarabelTension, MAX_CABLES, ReferenceVerdict, TensionDistributor, TensionError, TensionParams,
    Tensions, WrenchMatrix,
};
use nalgebra::{DMatrix, DVector, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Counts and worst errors over the feasible cases.
#[derive(Default, Debug)]
struct Stats {
    feasible: usize,
    infeasible: usize,
    max_diff: f64,
    max_residual: f64,
    max_bound_violation: f64,
    max_iterations: usize,
    max_kkt: f64,
    kkt_checked: usize,
    kkt_undetermined: usize,
    reference_failed: usize,
}

/// Independent optimality certificate for `t` (feasibility assumed checked): with the free set
/// `F` (strictly inside the bounds) determining the multipliers `mu` of `A t = w` by least
/// squares, `t - t~ = A^T mu + nu` must hold on `F` and `nu` must have the sign of the active
/// bound elsewhere (>= 0 at `t_min`, <= 0 at `t_max`). Returns the worst violation, or `None`
/// when `F` does not determine `mu` (fewer than `n` independent free rows).
fn kkt_violation(a: &WrenchMatrix, t: &Tensions, p: &TensionParams) -> Option<f64> {
    let (m, n) = (p.m, p.n);
    let free: Vec<usize> = (0..m)
        .filter(|&i| t[i] > p.t_min[i] + 1e-9 && t[i] < p.t_max[i] - 1e-9)
        .collect();
    let at_f = DMatrix::from_fn(free.len(), n, |r, k| a[(k, free[r])]);
    let g = |i: usize| t[i] - p.t_tilde(i);
    let g_f = DVector::from_fn(free.len(), |r, _| g(free[r]));
    let svd = at_f.clone().svd(true, true);
    if free.len() < n || svd.rank(1e-9 * svd.singular_values.max()) < n {
        return None;
    }
    let mu = svd.solve(&g_f, 1e-12).ok()?;
    let mut worst = (&at_f * &mu - &g_f).amax();
    for i in (0..m).filter(|i| !free.contains(i)) {
        let nu = g(i) - (0..n).map(|k| a[(k, i)] * mu[k]).sum::<f64>();
        let sign_error = if t[i] <= p.t_min[i] + 1e-9 { -nu } else { nu };
        worst = worst.max(sign_error);
    }
    Some(worst)
}

/// Equality to 1e-9, bounds to 1e-9, zero padding, KKT certificate when it is determined.
fn check_feasible_solution(
    a: &WrenchMatrix,
    w: &Vector6<f64>,
    t: &Tensions,
    p: &TensionParams,
    case: usize,
    s: &mut Stats,
) {
    let (m, n) = (p.m, p.n);
    let res = (a * t - w).rows(0, n).amax();
    assert!(res < 1e-9, "m {m} n {n} case {case}: |A t - w| = {res:e}");
    s.max_residual = s.max_residual.max(res);
    let viol = (0..m)
        .map(|i| (p.t_min[i] - t[i]).max(t[i] - p.t_max[i]))
        .fold(0.0, f64::max);
    assert!(
        viol < 1e-9,
        "m {m} n {n} case {case}: bound violation {viol:e}"
    );
    s.max_bound_violation = s.max_bound_violation.max(viol);
    assert!(t.rows(m, MAX_CABLES - m).iter().all(|x| *x == 0.0));
    match kkt_violation(a, t, p) {
        Some(v) => {
            assert!(v < 1e-9, "m {m} n {n} case {case}: KKT violation {v:e}");
            s.max_kkt = s.max_kkt.max(v);
            s.kkt_checked += 1;
        }
        None => s.kkt_undetermined += 1,
    }
}

fn cross_check(m: usize, n: usize, alpha: f64, cases: usize, seed: u64) -> Stats {
    let params = TensionParams::paper(m).with_task_dim(n).with_alpha(alpha);
    let mut ours = TensionDistributor::new(params.clone()).unwrap();
    let mut reference = ClarabelTension::new(&params).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = Stats::default();
    for case in 0..cases {
        let (a, w) = tension_support::random_problem(&mut rng, m);
        let mine = ours.solve_exact(&a, &w);
        s.max_iterations = s.max_iterations.max(ours.last_iterations());
        let r = reference.solve(&a, &w);
        match (mine, r.verdict()) {
            (Ok(t), ReferenceVerdict::Solved) => {
                s.feasible += 1;
                let diff = (t - r.tensions).amax();
                let obj = |x: &Tensions| {
                    (0..m)
                        .map(|i| 0.5 * (x[i] - params.t_tilde(i)).powi(2))
                        .sum::<f64>()
                };
                assert!(
                    diff < 1e-6,
                    "m {m} n {n} case {case}: |t - t_ref| = {diff:e}, objective {} vs {}",
                    obj(&t),
                    obj(&r.tensions)
                );
                s.max_diff = s.max_diff.max(diff);
                check_feasible_solution(&a, &w, &t, &params, case, &mut s);
            }
            (Err(TensionError::Infeasible), ReferenceVerdict::Infeasible) => s.infeasible += 1,
            (Ok(t), ReferenceVerdict::Inconclusive) => {
                // Clarabel gave up (seen once in ~15,000 cases: MaxIterations / InsufficientProgress
                // on a problem with 0.1 N feasibility margin): the KKT certificate decides.
                s.reference_failed += 1;
                let kkt = kkt_violation(&a, &t, &params);
                assert!(
                    kkt.is_some_and(|v| v < 1e-9),
                    "m {m} n {n} case {case}: clarabel {:?}, KKT {kkt:?}",
                    r.status
                );
                check_feasible_solution(&a, &w, &t, &params, case, &mut s);
            }
            (mine, verdict) => {
                panic!(
                    "m {m} n {n} case {case}: ours {mine:?}, clarabel {verdict:?} ({:?})",
                    r.status
                );
            }
        }
    }
    eprintln!("m {m:2} n {n} alpha {alpha}: {s:?}");
    assert!(
        s.reference_failed * 500 <= cases,
        "clarabel failed too often: {s:?}"
    );
    s
}

#[test]
fn tension_matches_clarabel_full_wrench() {
    for (k, m) in [6, 7, 8, 10, 16].into_iter().enumerate() {
        let s = cross_check(m, 6, 0.5, 2000, 1000 + k as u64);
        // Both verdicts must be exercised (m = 6 has no redundancy: mostly infeasible).
        assert!(s.feasible > 100, "m {m}: {s:?}");
        assert!(s.infeasible > 100, "m {m}: {s:?}");
    }
}

#[test]
fn tension_matches_clarabel_forces_only() {
    for (k, m) in [4, 5, 8].into_iter().enumerate() {
        let s = cross_check(m, 3, 0.5, 1000, 2000 + k as u64);
        assert!(s.feasible > 100, "m {m}: {s:?}");
        assert!(s.infeasible > 20, "m {m}: {s:?}");
    }
}

#[test]
fn tension_matches_clarabel_alpha_extremes() {
    for (k, (m, alpha)) in [(8, 0.0), (8, 1.0), (16, 0.0), (16, 1.0)]
        .into_iter()
        .enumerate()
    {
        let s = cross_check(m, 6, alpha, 500, 3000 + k as u64);
        assert!(
            s.feasible > 100 && s.infeasible > 20,
            "m {m} alpha {alpha}: {s:?}"
        );
    }
}
