//! The on-board hold: once actuation stops, each simulated autopilot holds its UAV's position,
//! so the payload stays where it was and every cable stays taut. The open-loop alternative
//! (level hover thrust) lets it drift, which this test also shows.

use acts_plant::failsafe::OnboardHold;
use acts_plant::setup::{hover_actuation, initial_state, params};
use acts_plant::{Actuation, ExternalForces, Plant};

fn hover_plant() -> (Plant, acts_config::Config) {
    let cfg = acts_config::Config::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/hover.toml"
    )))
    .unwrap();
    let p = params(&cfg);
    let init = initial_state(&cfg, &p).unwrap();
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
    let mut hold = OnboardHold::engage(plant.state());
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
