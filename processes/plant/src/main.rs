//! acts-plant: the simulated world. Steps the multibody model with the latest actuation and
//! publishes the measured state (with noise) and the ground truth.

use acts_kit::cycle::Outcome;
use acts_kit::ipc::CONTROL_BUFFER;
use acts_kit::{Args, Input, InputPort, Mode, Process, Wake, topology};
use acts_plant::Plant;
use acts_plant::setup::{export, hover_actuation, initial_state, params, schedule};
use acts_shm_types::{Actuation, FLAG_END, PlantState, service};
use nalgebra::Vector3;
use std::process::ExitCode;

fn main() -> ExitCode {
    acts_kit::main_with("plant", run)
}

fn run(args: Args) -> Result<(), String> {
    let p = Process::start("plant", args, true)?;
    let cfg = &p.config;
    let m = cfg.uavs();
    let pp = params(cfg);
    let init = initial_state(cfg, &pp).map_err(|e| e.to_string())?;
    let mut plant = Plant::new(pp, &init).map_err(|e| format!("plant: {e}"))?;
    let schedule = schedule(cfg).map_err(|e| e.to_string())?;

    let actuation: Input<Actuation> = p.session.subscribe(service::ACTUATION, CONTROL_BUFFER)?;
    let mut out = p
        .session
        .publish::<PlantState>(service::PLANT_STATE, topology::PLANT_STATE_READERS)?;
    let stats = p.stats_output()?;
    p.barrier(&[&out, &stats], &[&actuation])?;

    let ticks = p.session_ticks().max(1);
    let dt = cfg.plant.dt;
    let hold_ns = (cfg.plant.hold_ms * 1e6) as u64;
    let mut lp = p.cycle_loop(p.timed_or(&actuation, true), vec![&actuation], stats);
    let mut cmd = hover_actuation(cfg);
    let mut last_cmd_ns: Option<u64> = None;
    let mut tick: u64 = 0;
    // The disturbance applied during the step that produced the published state.
    let mut forces = schedule.forces_at(0.0);
    while let Wake::Cycle(c) = lp.wait()? {
        let mut stale = false;
        let mut error = false;
        if c.index > 0 {
            // Latest actuation, held when none is fresh; after hold_ms the UAVs fall back to
            // level hover thrust (what a real fleet's failsafe would do).
            if let Some(fresh) = actuation.with(|a, h| (h.publish_ns, *a))
                && last_cmd_ns != Some(fresh.0)
            {
                last_cmd_ns = Some(fresh.0);
                for i in 0..m {
                    cmd.uav[i].thrust = fresh.1.thrust[i];
                    cmd.uav[i].torque = Vector3::from(fresh.1.torque[i]);
                }
            }
            if p.args.mode == Mode::Realtime
                && last_cmd_ns.is_none_or(|t| c.wake_ns.saturating_sub(t) > hold_ns)
            {
                stale = true;
                cmd = hover_actuation(cfg);
            }
            forces = schedule.forces_at(plant.time());
            if let Err(e) = plant.step(&cmd, &forces) {
                error = true;
                tracing::warn!(tick, "plant step rejected: {e}");
                if matches!(e, acts_plant::StepError::NonFiniteState) {
                    return Err(format!(
                        "the simulation diverged at t = {:.3} s",
                        plant.time()
                    ));
                }
            }
            tick += 1;
        }
        let last = tick + 1 >= ticks;
        let truth = *plant.state();
        let measured = plant.measure();
        let clearance = plant.clearance();
        let mut h = lp.header(&c, tick, actuation.header().as_ref(), stale || error);
        if last {
            h.flags |= FLAG_END;
        }
        out.publish(h, |s| {
            s.count = m as u32;
            s.time_s = tick as f64 * dt;
            export(&truth, &mut s.truth);
            export(&measured, &mut s.measured);
            s.collision = clearance.collision as u32;
            s.clearance_payload = clearance.payload.min(f64::MAX);
            s.disturbance_payload = forces.payload.into();
            for (o, c) in s.clearance_obstacle.iter_mut().zip(&clearance.per_obstacle) {
                *o = c.map(|d| d.min(f64::MAX));
            }
            for i in 0..m {
                s.clearance_cable[i] = clearance.cable[i].min(f64::MAX);
                s.clearance_uav[i] = clearance.uav[i].min(f64::MAX);
                s.disturbance_uav[i] = forces.uav[i].into();
            }
        })?;
        lp.finish(&c, Outcome::new(stale, error));
        if last || c.end {
            break;
        }
    }
    lp.close();
    Ok(())
}
