//! The on-board hold: once actuation stops, each simulated autopilot brakes its UAV to a stop
//! and holds it there, so the payload stays (or stops within the braking distance when it was
//! moving) and every cable stays taut. The open-loop alternative (level hover thrust) lets it
//! drift, and stopping a cruising fleet dead snaps its cables; these tests show both.

use acts_plant::failsafe::OnboardHold;
use acts_plant::setup::{hover_actuation, initial_state, params};
use acts_plant::{Actuation, ExternalForces, Plant};

fn hover_plant() -> (Plant, acts_config::Config) {
    cruising_plant(0.0)
}

/// The hover trim, every body moving along +x at `speed` m/s.
fn cruising_plant(speed: f64) -> (Plant, acts_config::Config) {
    let cfg = acts_config::Config::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/hover.toml"
    )))
    .unwrap();
    let p = params(&cfg);
    let mut init = initial_state(&cfg, &p).unwrap();
    let v = nalgebra::Vector3::x() * speed;
    init.payload_velocity = v;
    for u in init.uav.iter_mut().take(cfg.uavs()) {
        u.velocity = v;
    }
    let mut plant = Plant::new(p, &init).unwrap();
    // One step, so that the state carries the cables' tensions (as when a hold begins).
    plant
        .step(&hover_actuation(&cfg), &ExternalForces::zero())
        .unwrap();
    (plant, cfg)
}

/// Runs `seconds` of simulated time with `command` choosing each step's actuation; returns the
/// payload's largest distance from its start and the tension range.
fn run(
    plant: &mut Plant,
    seconds: f64,
    mut command: impl FnMut(&Plant, &mut Actuation),
) -> (f64, f64, f64) {
    let p0 = plant.state().payload.position;
    let m = plant.m();
    let steps = (seconds / plant.params().solver.dt).round() as usize;
    let (mut dev, mut t_min, mut t_max) = (0.0_f64, f64::MAX, 0.0_f64);
    let mut a = Actuation::default();
    for k in 0..steps {
        command(plant, &mut a);
        let s = plant.step(&a, &ExternalForces::zero()).unwrap();
        dev = dev.max((s.payload.position - p0).norm());
        for c in &s.cable[..m] {
            t_min = t_min.min(c.tension);
            t_max = t_max.max(c.tension);
        }
        if std::env::var("ACTS_TRACE").is_ok() && k % 250 == 0 {
            eprintln!("{k} dev {dev:.4} t {t_min:.2}..{t_max:.2}");
        }
    }
    (dev, t_min, t_max)
}

#[test]
fn the_onboard_hold_keeps_the_payload_and_the_cables_taut() {
    let (mut plant, cfg) = hover_plant();
    let mut hold = OnboardHold::engage(plant.state(), cfg.plant.hold_deceleration);
    let (dev, t_min, t_max) = run(&mut plant, 3.0, |p, a| {
        hold.command(p.params(), p.state(), a)
    });
    // The fault campaign's mark: within 5 cm of the hold point, tensions within the limits.
    assert!(dev < 0.05, "payload moved {dev} m");
    assert!(
        t_min >= cfg.limits.tension_min && t_max <= cfg.limits.tension_max,
        "tensions {t_min}..{t_max} N"
    );
}

#[test]
fn open_loop_hover_thrust_lets_the_payload_drift() {
    let (mut plant, cfg) = hover_plant();
    let hover = hover_actuation(&cfg);
    let (dev, _, _) = run(&mut plant, 3.0, |_, a| *a = hover);
    assert!(dev > 0.2, "open loop held the payload within {dev} m");
}

/// Runs the hold on a fleet cruising at 1 m/s; returns the payload's distance from where the
/// braking should stop it (p0 + pi v^2 / 4a along x, a the hold's deceleration) at the end and the
/// tension range.
fn brake_from_cruise(deceleration: f64, seconds: f64) -> (f64, f64, f64, acts_config::Config) {
    let (mut plant, cfg) = cruising_plant(1.0);
    let p0 = plant.state().payload.position;
    let mut hold = OnboardHold::engage(plant.state(), deceleration);
    let (_, t_min, t_max) = run(&mut plant, seconds, |p, a| {
        hold.command(p.params(), p.state(), a)
    });
    let stop =
        p0 + nalgebra::Vector3::x() * acts_model::braking::stopping_distance(1.0, deceleration);
    let miss = (plant.state().payload.position - stop).norm();
    eprintln!(
        "braking at {deceleration} m/s^2: {miss:.4} m from the stop, tensions {t_min:.2}..{t_max:.2} N"
    );
    (miss, t_min, t_max, cfg)
}

#[test]
fn a_cruising_fleet_brakes_to_its_stopping_point_with_taut_cables() {
    // 1 m/s at the default 0.5 m/s^2: pi s and pi/2 m of braking, then 1.9 s of hold.
    let (miss, t_min, t_max, cfg) = brake_from_cruise(0.5, 5.0);
    assert!(miss < 0.05, "payload {miss} m from the stopping point");
    assert!(
        t_min >= cfg.limits.tension_min && t_max <= cfg.limits.tension_max,
        "tensions {t_min}..{t_max} N"
    );
}

#[test]
fn stopping_a_cruising_fleet_dead_leaves_the_tension_bounds() {
    // What the braking avoids: the hold at 10 m/s^2 (about a dead stop from 1 m/s).
    let (_, t_min, t_max, cfg) = brake_from_cruise(10.0, 2.0);
    assert!(
        t_min < cfg.limits.tension_min || t_max > cfg.limits.tension_max,
        "tensions {t_min}..{t_max} N stayed within bounds"
    );
}
