//! acts-controller: reference + measured state -> UAV thrust and torque, every cycle.

use acts_controller::closed_loop::ClosedLoop;
use acts_kit::cycle::Outcome;
use acts_kit::ipc::CONTROL_BUFFER;
use acts_kit::{Args, Input, InputPort, Pacing, Process, Wake, topology};
use acts_shm_types::{Actuation, PlantState, Reference, service};
use std::process::ExitCode;

fn main() -> ExitCode {
    acts_kit::main_with("controller", run)
}

fn run(args: Args) -> Result<(), String> {
    let p = Process::start("controller", args, false)?;
    let cfg = &p.config;
    let mut ctrl = ClosedLoop::from_config(cfg).map_err(|e| e.to_string())?;
    let reference: Input<Reference> = p.session.subscribe(service::REFERENCE, CONTROL_BUFFER)?;
    let state: Input<PlantState> = p.session.subscribe(service::PLANT_STATE, CONTROL_BUFFER)?;
    let mut out = p
        .session
        .publish::<Actuation>(service::ACTUATION, topology::ACTUATION_READERS)?;
    let stats = p.stats_output()?;
    p.barrier(&[&out, &stats], &[&reference, &state])?;

    let hold_ns = (cfg.controller.hold_ms * 1e6) as u64;
    let pacing = Pacing::OnInput {
        trigger: &reference,
        kick_first: false,
    };
    let mut lp = p.cycle_loop(pacing, vec![&reference, &state], stats);
    // The last good actuation and when it was computed: held through short input faults.
    let mut last = Actuation::default();
    let mut last_ok_ns: Option<u64> = None;
    while let Wake::Cycle(c) = lp.wait()? {
        let tick = state.header().map_or(0, |h| h.tick);
        let age = state
            .header()
            .map(|h| c.wake_ns.saturating_sub(h.publish_ns));
        let stale = p.args.mode == acts_kit::Mode::Realtime && age.is_none_or(|a| a > hold_ns);
        let mut error = false;
        let computed = if stale {
            None
        } else {
            let mut a = Actuation::default();
            let r = reference
                .with(|r, _| state.with(|x, _| ctrl.step(r, &x.measured, &mut a)))
                .flatten();
            match r {
                Some(Ok(())) => Some(a),
                Some(Err(e)) => {
                    error = true;
                    tracing::warn!(tick, "controller step: {e}; holding the last actuation");
                    None
                }
                None => None,
            }
        };
        match computed {
            Some(a) => {
                last = a;
                last_ok_ns = Some(c.wake_ns);
            }
            None => {
                // Hold, then the safe state.
                if last_ok_ns.is_none_or(|t| c.wake_ns.saturating_sub(t) > hold_ns) {
                    ctrl.safe_state(cfg, &mut last);
                }
            }
        }
        let h = lp.header(&c, tick, reference.header().as_ref(), stale || error);
        out.publish(h, |o| *o = last)?;
        lp.finish(&c, Outcome::new(stale, error));
        if c.end {
            break;
        }
    }
    lp.close();
    Ok(())
}
