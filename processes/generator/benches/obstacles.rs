//! Per-cycle cost of the obstacle inputs: sphere placement, BVH query and Eqs. 27-28
//! ([`ObstacleAvoidance::compute`]) for the default 8-cable system (52 spheres) among 10,
//! 1,000 and 10,000 random boxes (half extents 0.1-0.8 m) and spheres (radius 0.1-0.6 m) in a
//! 100 m x 100 m x 10 m region, six of them placed within delta_max of the system. The payload
//! moves a little every cycle. Two layouts: `free`, the system flies in a clear zone and only
//! the six placed obstacles are near it (what a flyable scene looks like); `uniform`, the
//! random obstacles also fill the system's own space (~7 % of the volume at 10,000: a
//! worst case with dozens of sphere-obstacle pairs in range).
//! Prints a markdown table (p50 / p99 / max in microseconds over 20,000 cycles) and the BVH
//! depth: parry's traversal stack is inline up to depth 32, so a shallower tree means the
//! query does not allocate (the rest uses fixed buffers). Requirement: p99 < 50 us at 10,000.
//!
//! Run: `cargo bench -p acts-generator --bench obstacles [-- CYCLES]`.

use acts_generator::avoidance::ObstacleAvoidance;
use acts_generator::obstacles::{Obstacle, ObstacleSet, SystemShapes};
use acts_generator::potential::Potential;
use acts_model::{direction_from_angles, rotation_from_rpy};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

const M: usize = 8;
const DEFAULT_CYCLES: usize = 20_000;
const WARMUP: usize = 1_000;
const P0: Vector3<f64> = Vector3::new(0.0, 0.0, 4.0);

struct Formation {
    pb: [Vector3<f64>; M],
    n: [Vector3<f64>; M],
    rho: [f64; M],
}

/// config/hover.toml: 2 m cables at 40 deg, azimuths 0..315 deg, 0.28 m attachment circle.
fn formation() -> Formation {
    let az = |i: usize| (45.0 * i as f64).to_radians();
    Formation {
        pb: std::array::from_fn(|i| Vector3::new(0.28 * az(i).cos(), 0.28 * az(i).sin(), 0.1)),
        n: std::array::from_fn(|i| direction_from_angles(40f64.to_radians(), az(i))),
        rho: [2.0; M],
    }
}

/// Six obstacles within delta_max of the hovering system, then random boxes and spheres.
fn obstacles(count: usize, layout: Layout, f: &Formation, rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let mut out = Vec::with_capacity(count);
    for (i, gap) in [(0usize, 0.5), (2, 0.7), (5, 0.4)] {
        let a = P0 + f.pb[i] + f.n[i] * f.rho[i];
        let outward = Vector3::new(f.n[i].x, f.n[i].y, 0.0).normalize();
        out.push(Obstacle::Sphere {
            center: a + outward * (0.25 + 0.3 + gap),
            radius: 0.3,
        });
    }
    out.push(Obstacle::Cuboid {
        center: P0 - Vector3::new(0.0, 0.0, 0.235 + 0.6 + 0.5),
        half_extents: Vector3::new(1.0, 1.0, 0.5),
        yaw: 0.4,
    });
    let a3 = P0 + f.pb[3] + f.n[3] * f.rho[3];
    out.push(Obstacle::Capsule {
        a: Vector3::new(a3.x + 0.8, a3.y + 0.8, 0.0),
        b: Vector3::new(a3.x + 0.8, a3.y + 0.8, 10.0),
        radius: 0.2,
    });
    let a6 = P0 + f.pb[6] + f.n[6] * f.rho[6];
    out.push(Obstacle::Cuboid {
        center: a6 + Vector3::new(0.0, -1.6, 0.0),
        half_extents: Vector3::new(3.0, 0.5, 3.0),
        yaw: 0.0,
    });
    // Hover-pose extent of the system (UAV spheres reach 2.06 m out, 1.64 m up) plus the
    // wobble and delta_max: the `free` layout keeps random obstacles out of it.
    let zone_lo = P0 + Vector3::new(-2.1, -2.1, -0.3) - Vector3::repeat(1.2);
    let zone_hi = P0 + Vector3::new(2.1, 2.1, 1.7) + Vector3::repeat(1.2);
    while out.len() < count {
        let c = Vector3::new(
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(0.0..10.0),
        );
        let (o, reach) = if rng.random_bool(0.5) {
            let h = Vector3::new(
                rng.random_range(0.1..0.8),
                rng.random_range(0.1..0.8),
                rng.random_range(0.1..0.8),
            );
            let o = Obstacle::Cuboid {
                center: c,
                half_extents: h,
                yaw: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            };
            (o, h.norm())
        } else {
            let radius = rng.random_range(0.1..0.6);
            (Obstacle::Sphere { center: c, radius }, radius)
        };
        let near = (0..3).all(|a| c[a] + reach > zone_lo[a] && c[a] - reach < zone_hi[a]);
        if layout == Layout::Uniform || !near {
            out.push(o);
        }
    }
    out.truncate(count);
    out
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    Free,
    Uniform,
}

struct Row {
    layout: Layout,
    obstacles: usize,
    build_ms: f64,
    pairs: f64,
    candidates: f64,
    p50: f64,
    p99: f64,
    max: f64,
    depth: u32,
}

fn run(count: usize, layout: Layout, seed: u64, cycles: usize) -> Row {
    let f = formation();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let obs = obstacles(count, layout, &f, &mut rng);
    let t = Instant::now();
    let set = ObstacleSet::new(&obs).expect("valid obstacles");
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    let depth = set.bvh_depth();
    let mut av = ObstacleAvoidance::new(set, SystemShapes::default(), Potential::default());
    let mut times = vec![0.0f64; cycles];
    let (mut pairs, mut candidates) = (0usize, 0usize);

    let mut cycle = |k: usize| {
        // A slow 0.2 m, 3 deg wobble around the hover pose: the near obstacles stay near.
        let phase = 2.0 * std::f64::consts::PI * k as f64 / 2_000.0;
        let p = P0 + Vector3::new(0.2 * phase.sin(), 0.2 * phase.cos(), 0.05 * phase.sin());
        let r = rotation_from_rpy(&Vector3::new(0.0, 0.0, 0.05 * phase.sin()));
        let t = Instant::now();
        let out = av.compute(&p, &r, &f.pb, &f.n, &f.rho);
        let dt = t.elapsed().as_secs_f64() * 1e6;
        (black_box(out).expect("valid input"), dt)
    };
    for k in 0..WARMUP {
        cycle(k);
    }
    for (k, slot) in times.iter_mut().enumerate() {
        let (out, dt) = cycle(WARMUP + k);
        *slot = dt;
        pairs += out.stats.in_range;
        candidates += out.stats.candidates;
    }

    times.sort_unstable_by(f64::total_cmp);
    let q = |p: f64| times[((cycles as f64 * p) as usize).min(cycles - 1)];
    Row {
        layout,
        obstacles: count,
        build_ms,
        pairs: pairs as f64 / cycles as f64,
        candidates: candidates as f64 / cycles as f64,
        p50: q(0.50),
        p99: q(0.99),
        max: times[cycles - 1],
        depth,
    }
}

fn main() -> ExitCode {
    // `cargo bench` passes `--bench`; a number sets the cycle count.
    let cycles = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(DEFAULT_CYCLES)
        .max(1);
    let spheres = SystemShapes::default().sphere_count(M);
    let mut rows = Vec::new();
    for layout in [Layout::Free, Layout::Uniform] {
        for n in [10, 1_000, 10_000] {
            rows.push(run(n, layout, 2024 + n as u64, cycles));
        }
    }
    println!(
        "obstacle inputs per cycle (place + BVH query + Eqs. 27-28), m = {M}, {spheres} spheres, \
         delta_max = {} m, {cycles} cycles\n",
        Potential::default().delta_max()
    );
    println!(
        "| layout | obstacles | build (ms) | pairs in range | candidates | p50 (us) | p99 (us) | max (us) | BVH depth |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        println!(
            "| {} | {} | {:.2} | {:.1} | {:.1} | {:.2} | {:.2} | {:.1} | {} |",
            if r.layout == Layout::Free {
                "free"
            } else {
                "uniform"
            },
            r.obstacles,
            r.build_ms,
            r.pairs,
            r.candidates,
            r.p50,
            r.p99,
            r.max,
            r.depth
        );
    }
    let big: Vec<&Row> = rows.iter().filter(|r| r.obstacles == 10_000).collect();
    let timing_ok = big.iter().all(|r| r.p99 < 50.0);
    let stack_ok = rows.iter().all(|r| r.depth <= 32);
    for r in &big {
        println!(
            "\np99 at {} obstacles ({:?}): {:.2} us ({} 50 us)",
            r.obstacles,
            r.layout,
            r.p99,
            if r.p99 < 50.0 { "<" } else { "NOT <" },
        );
    }
    println!(
        "BVH depth {} 32 everywhere (parry's traversal stack stays inline)",
        if stack_ok { "<=" } else { "NOT <=" }
    );
    if timing_ok && stack_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
