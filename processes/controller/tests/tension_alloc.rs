//! Zero heap allocations per `TensionDistributor::solve` after construction, checked with a
//! counting global allocator (kept in its own test binary).

mod tension_support;

use acts_controller::tension::{TensionDistributor, TensionParams, WrenchMatrix};
use acts_kit::alloc_count::{CountingAllocator, allocations_during};
use nalgebra::Vector6;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn tension_solve_does_not_allocate() {
    // The counter works: a Vec allocates.
    assert_eq!(
        allocations_during(|| drop(std::hint::black_box(vec![1u8; 8]))).1,
        1
    );

    let mut rng = ChaCha8Rng::seed_from_u64(7);
    // Every path: m = n, m - n = 1, m - n >= 2, forces only, infeasible, rank deficient, NaN.
    for (m, n) in [(6, 6), (7, 6), (8, 6), (16, 6), (4, 3), (16, 1)] {
        let mut problems: Vec<(WrenchMatrix, Vector6<f64>)> = (0..300)
            .map(|_| tension_support::random_problem(&mut rng, m))
            .collect();
        problems.push((WrenchMatrix::zeros(), problems[0].1));
        problems.push((problems[0].0, Vector6::repeat(f64::NAN)));
        problems.push((problems[0].0, Vector6::repeat(500.0)));
        let params = TensionParams::paper(m).with_task_dim(n);
        let mut dist = TensionDistributor::new(params).unwrap();
        let mut feasible = 0;
        let (_, allocations) = allocations_during(|| {
            for (a, w) in &problems {
                feasible += usize::from(dist.solve(a, w).feasible);
            }
        });
        assert_eq!(allocations, 0, "m {m} n {n}");
        assert!(feasible > 0 && dist.infeasible_count() >= 3, "m {m} n {n}");
    }
}
