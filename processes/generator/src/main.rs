//! acts-generator: turns operator commands and the plant state into the reference trajectory.

use acts_generator::generator::Generator;
use acts_kit::cycle::Outcome;
use acts_kit::ipc::CONTROL_BUFFER;
use acts_kit::{Args, Input, InputPort, Mode, Pacing, Process, Wake, topology};
use acts_shm_types::{HapticCommand, PlantState, Reference, service};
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

    let mut generator = Generator::from_config(cfg).map_err(|e| e.to_string())?;
    let mut last = Reference::default();
    generator
        .step(&HapticCommand::default(), &mut last)
        .map_err(|e| e.to_string())?;
    // A command older than this is not the operator's any more: zero input (payload held).
    let stale_ns = (cfg.haptic.stale_ms * 1e6) as u64;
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
        let stale = p.args.mode == Mode::Realtime
            && origin.is_none_or(|h| c.wake_ns.saturating_sub(h.publish_ns) > stale_ns);
        let cmd = match command.with(|c, _| *c) {
            Some(c) if !stale && c.device_ok != 0 => c,
            _ => HapticCommand::default(),
        };
        // On a failed step the last good reference is held (the payload stays put).
        let mut next = last;
        let error = match generator.step(&cmd, &mut next) {
            Ok(()) => {
                last = next;
                false
            }
            Err(e) => {
                tracing::warn!(tick, "generator step: {e}; holding the last reference");
                true
            }
        };
        let h = lp.header(&c, tick, origin.as_ref(), stale);
        out.publish(h, |r| *r = last)?;
        lp.finish(&c, Outcome::new(stale, error));
        if c.end {
            break;
        }
    }
    lp.close();
    Ok(())
}
