//! Latency of the tension distribution (Eqs. 38-42): the exact null-space solver against the
//! clarabel reference, on random feasible problems (seeded). Prints p50/p99/max in microseconds.
//!
//! `cargo bench -p acts-controller --bench tension [-- N]` (N problems per size, default 20000).
//! m = 4 uses the forces-only task (n = 3): with the full wrench (n = 6) m must be >= 6.

#[path = "../tests/tension_support/mod.rs"]
mod tension_support;

use std::hint::black_box;
use std::time::Instant;

use acts_controller::tension::{
    ClarabelTension, ReferenceVerdict, TensionDistributor, TensionParams, WrenchMatrix,
};
use nalgebra::Vector6;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

type Problem = (WrenchMatrix, Vector6<f64>);

/// `count` problems that the exact solver finds feasible.
fn feasible_problems(m: usize, n: usize, count: usize, seed: u64) -> Vec<Problem> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut dist = TensionDistributor::new(TensionParams::paper(m).with_task_dim(n)).unwrap();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let (a, w) = tension_support::random_problem(&mut rng, m);
        if dist.solve_exact(&a, &w).is_ok() {
            out.push((a, w));
        }
    }
    out
}

struct Timing {
    p50: f64,
    p99: f64,
    max: f64,
    /// Mean iterations reported by `solve`.
    iterations: f64,
    /// Solves that did not succeed.
    failed: usize,
}

/// Times `solve` (returns iterations and success) on every problem after a warm-up pass over
/// the first 1000; microseconds.
fn time_all(problems: &[Problem], mut solve: impl FnMut(&Problem) -> (u64, bool)) -> Timing {
    for p in problems.iter().take(1000) {
        black_box(solve(p));
    }
    let (mut iterations, mut failed) = (0u64, 0usize);
    let mut us: Vec<f64> = problems
        .iter()
        .map(|p| {
            let start = Instant::now();
            let (it, ok) = black_box(solve(black_box(p)));
            let elapsed = start.elapsed().as_secs_f64() * 1e6;
            iterations += it;
            failed += usize::from(!ok);
            elapsed
        })
        .collect();
    us.sort_by(f64::total_cmp);
    let at = |q: f64| us[((us.len() as f64 * q) as usize).min(us.len() - 1)];
    Timing {
        p50: at(0.5),
        p99: at(0.99),
        max: us[us.len() - 1],
        iterations: iterations as f64 / problems.len() as f64,
        failed,
    }
}

fn row(m: usize, n: usize, solver: &str, t: &Timing, note: &str) {
    println!(
        "| {m:2} | {n} | {solver:<27} | {:8.2} | {:8.2} | {:9.2} | {note}",
        t.p50, t.p99, t.max
    );
}

fn main() {
    let count = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(20_000);
    println!("tension distribution, {count} random feasible problems per size, times in us");
    println!("| m  | n | solver                      |      p50 |      p99 |       max | notes");
    println!("|----|---|-----------------------------|----------|----------|-----------|------");
    for (k, (m, n)) in [(4, 3), (6, 6), (7, 6), (8, 6), (16, 6)]
        .into_iter()
        .enumerate()
    {
        let problems = feasible_problems(m, n, count, 42 + k as u64);
        let params = TensionParams::paper(m).with_task_dim(n);

        let mut dist = TensionDistributor::new(params.clone()).unwrap();
        let t = time_all(&problems, |(a, w)| {
            let out = dist.solve(a, w);
            (out.iterations as u64, out.feasible)
        });
        let note = format!(
            "{:.2} active-set iterations, {} failed",
            t.iterations, t.failed
        );
        row(m, n, "exact (null space + GI)", &t, &note);

        let configs = [
            ("clarabel update, eps 1e-12", 1e-12, false),
            ("clarabel update, eps 1e-10", 1e-10, false),
            ("clarabel rebuild, eps 1e-10", 1e-10, true),
        ];
        for (name, eps, rebuild) in configs {
            let mut reference = ClarabelTension::new(&params)
                .unwrap()
                .with_tolerance(eps)
                .unwrap()
                .rebuild_each_call(rebuild);
            let t = time_all(&problems, |(a, w)| {
                let r = reference.solve(a, w);
                (
                    u64::from(r.iterations),
                    r.verdict() == ReferenceVerdict::Solved,
                )
            });
            let note = format!(
                "{:.1} IPM iterations, {} not Solved",
                t.iterations, t.failed
            );
            row(m, n, name, &t, &note);
        }
    }
}
