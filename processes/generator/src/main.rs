//! acts-generator: turns operator commands and the plant state into the reference trajectory.

use acts_generator::formation::Formation;
use acts_generator::hover::HoverReference;
use acts_kit::cycle::Outcome;
use acts_kit::ipc::CONTROL_BUFFER;
use acts_kit::{Args, Input, InputPort, Mode, Pacing, Process, Wake, topology};
use acts_shm_types::{HapticCommand, PlantState, Reference, service};
use nalgebra::Vector3;
use std::process::ExitCode;

fn main() -> ExitCode {
    acts_kit::main_with("generator", run)
}

fn run(args: Args) -> Result<(), String> {
    let p = Process::start("generator", args, false)?;
    let cfg = &p.config;
    let command: Input<HapticCommand> = p
        .session
        .subscribe(service::HAPTIC_COMMAND, CONTROL_BUFFER)?;
    let state: Input<PlantState> = p.session.subscribe(service::PLANT_STATE, CONTROL_BUFFER)?;
    let mut out = p
        .session
        .publish::<Reference>(service::REFERENCE, topology::REFERENCE_READERS)?;
    let stats = p.stats_output()?;
    p.barrier(&[&out, &stats], &[&command, &state])?;

    let rpy = Vector3::from(cfg.initial.rpy_deg).map(f64::to_radians);
    let hover = HoverReference::new(
        Formation::from_config(cfg),
        Vector3::from(cfg.initial.position),
        rpy,
    );
    // Lockstep: the operator command of tick k completes the inputs of tick k.
    // Realtime: the plant state is the primary input; the latest command is used.
    let trigger: &dyn InputPort = match p.args.mode {
        Mode::Lockstep => &command,
        Mode::Realtime => &state,
    };
    let pacing = Pacing::OnInput {
        trigger,
        kick_first: false,
    };
    let mut lp = p.cycle_loop(pacing, vec![&command, &state], stats);
    while let Wake::Cycle(c) = lp.wait()? {
        let tick = state.header().map_or(0, |h| h.tick);
        let origin = command.header();
        let h = lp.header(&c, tick, origin.as_ref(), false);
        out.publish(h, |r| hover.fill(r))?;
        lp.finish(&c, Outcome::default());
        if c.end {
            break;
        }
    }
    lp.close();
    Ok(())
}
