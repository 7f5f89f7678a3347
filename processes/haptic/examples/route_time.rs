//! How long the virtual operator takes to plan its route through a scene:
//!   cargo run --release -p acts-haptic --example route_time -- CONFIG [REPEATS]
//! Prints the route (waypoints, squeezed stretches) and the planning time per run.

use acts_config::Config;
use acts_generator::obstacles::ObstacleSet;
use acts_haptic::route;
use acts_haptic::setup::{formation_model, route_params};
use nalgebra::Vector3;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: route_time CONFIG [REPEATS]");
        std::process::exit(2);
    };
    let repeats: u32 = args.next().and_then(|r| r.parse().ok()).unwrap_or(20);
    let cfg = Config::load(std::path::Path::new(&path)).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(2)
    });
    let set = ObstacleSet::from_config(&cfg.obstacles).expect("obstacles");
    let (f, p) = (formation_model(&cfg), route_params(&cfg));
    let start = Vector3::from(cfg.initial.position);
    let goals: Vec<Vector3<f64>> = cfg
        .haptic
        .operator
        .waypoints
        .iter()
        .map(|w| Vector3::from(*w))
        .collect();
    let mut best = f64::INFINITY;
    let mut planned = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        planned = Some(route::plan(&start, &goals, &set, &f, &p));
        best = best.min(t.elapsed().as_secs_f64());
    }
    match planned.unwrap() {
        Ok(r) => {
            println!("{} waypoint(s), {:.1} m", r.waypoints.len(), r.length());
            for x in &r.sections {
                println!(
                    "  squeezed {:+.0} deg from {:.1} to {:.1} m",
                    x.offset.to_degrees(),
                    x.from,
                    x.to
                );
            }
        }
        Err(e) => println!("{e}"),
    }
    println!(
        "planning: {:.1} ms (best of {repeats}), {} obstacles",
        best * 1e3,
        set.len()
    );
}
