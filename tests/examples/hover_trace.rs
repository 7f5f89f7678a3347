//! In-process closed loop (plant + controller + hover reference, no IPC), printing a trace
//! every 0.1 s: for tuning gains and debugging physics without the processes.
//!   cargo run --release -p acts-tests --example hover_trace -- config/hover.toml 5
use acts_controller::closed_loop::ClosedLoop;
use acts_generator::hover::HoverReference;
use acts_plant::Plant;
use acts_plant::setup::{export, hover_actuation, initial_state, params, schedule};
use acts_shm_types::{Actuation, Reference, SystemState};
use nalgebra::Vector3;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let path = a.get(1).map(String::as_str).unwrap_or("config/hover.toml");
    let cfg = acts_config::Config::load(std::path::Path::new(path)).unwrap();
    let secs: f64 = a.get(2).map(|s| s.parse().unwrap()).unwrap_or(5.0);
    let m = cfg.uavs();
    let pp = params(&cfg);
    let init = initial_state(&cfg, &pp).unwrap();
    let mut plant = Plant::new(pp, &init).unwrap();
    let schedule = schedule(&cfg).unwrap();
    let rpy = Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians);
    let hover = HoverReference::new(
        acts_generator::formation::from_config(&cfg),
        Vector3::from(cfg.initial.position),
        rpy,
    );
    let mut reference = Reference::default();
    hover.fill(&mut reference);
    let mut ctrl = ClosedLoop::from_config(&cfg).unwrap();
    let mut cmd = hover_actuation(&cfg);
    let n = (secs / cfg.plant.dt) as usize;
    let (mut tmin, mut tmax) = ((f64::INFINITY, 0.0), (0.0f64, 0.0));
    for k in 0..n {
        let mut measured = SystemState::default();
        export(&plant.measure(), &mut measured);
        let mut act = Actuation::default();
        if let Err(e) = ctrl.step(&reference, &measured, &mut act) {
            println!("step error {e}");
        }
        for i in 0..m {
            cmd.uav[i].thrust = act.thrust[i];
            cmd.uav[i].torque = Vector3::from(act.torque[i]);
        }
        plant.step(&cmd, &schedule.forces_at(plant.time())).unwrap();
        let s = plant.state();
        for i in 0..m {
            let t = s.cable[i].tension;
            if t < tmin.0 {
                tmin = (t, s.time);
            }
            if t > tmax.0 {
                tmax = (t, s.time);
            }
            if !(0.1..=10.0).contains(&t) && k % 10 == 0 {
                println!(
                    "  t={:.3} cable {i}: {t:.3} N (requested {:.3})",
                    s.time, act.tension_ref[i]
                );
            }
        }
        let detail = std::env::var("ACTS_TRACE_FROM")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .is_some_and(|t0| s.time >= t0 && s.time < t0 + 0.8 && k % 20 == 0);
        if detail {
            println!(
                "   f_r={:?}",
                act.wrench_ref.map(|x| (x * 100.0).round() / 100.0)
            );
        }
        if k % 100 == 0 || k < 5 || detail {
            let e = s.payload.position - Vector3::from(cfg.initial.position);
            let t: Vec<String> = (0..m)
                .map(|i| format!("{:.2}", s.cable[i].tension))
                .collect();
            let tr: Vec<String> = (0..m)
                .map(|i| format!("{:.2}", act.tension_ref[i]))
                .collect();
            let u0 = s.uav[0].position - Vector3::from(reference.anchor[0]);
            println!(
                "t={:.3} e=({:+.4},{:+.4},{:+.4}) rot={:.3}deg uav0_e=({:+.3},{:+.3},{:+.3}) thrust0={:.2} T=[{}] Tref=[{}]",
                s.time,
                e.x,
                e.y,
                e.z,
                s.payload.orientation.angle().to_degrees(),
                u0.x,
                u0.y,
                u0.z,
                act.thrust[0],
                t.join(" "),
                tr.join(" ")
            );
        }
    }
    println!(
        "tension min {:.3} N at {:.3} s, max {:.3} N at {:.3} s",
        tmin.0, tmin.1, tmax.0, tmax.1
    );
}
