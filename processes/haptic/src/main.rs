//! acts-haptic: the 1 kHz device loop. Reads the driver, publishes the operator command,
//! measures the chain latency from its own command to the plant state that includes it.

use acts_haptic::script::ScriptDriver;
use acts_kit::clock::now_ns;
use acts_kit::cycle::Outcome;
use acts_kit::ipc::CONTROL_BUFFER;
use acts_kit::{Args, Input, InputPort, Mode, Process, Wake, topology};
use acts_shm_types::{HapticCommand, PlantState, service};
use std::process::ExitCode;

fn main() -> ExitCode {
    acts_kit::main_with("haptic", run)
}

fn run(args: Args) -> Result<(), String> {
    let p = Process::start("haptic", args, true)?;
    let state: Input<PlantState> = p.session.subscribe(service::PLANT_STATE, CONTROL_BUFFER)?;
    let mut out = p
        .session
        .publish::<HapticCommand>(service::HAPTIC_COMMAND, topology::HAPTIC_COMMAND_READERS)?;
    let stats = p.stats_output()?;
    p.barrier(&[&out, &stats], &[&state])?;

    let mut driver = ScriptDriver::new(p.config.haptic.script.clone());
    let dt = p.config.plant.dt;
    let stale_ns = (p.config.haptic.stale_ms * 1e6) as u64;
    let mut lp = p.cycle_loop(p.timed_or(&state, false), vec![&state], stats);
    let start_ns = now_ns();
    let mut last_origin_seq = None;
    while let Wake::Cycle(c) = lp.wait()? {
        let header = state.header();
        // Chain latency: the first plant state that carries our command's stamp.
        if let Some(h) = header
            && h.origin_ns > 0
            && Some(h.origin_seq) != last_origin_seq
        {
            last_origin_seq = Some(h.origin_seq);
            lp.recorder
                .chain
                .record_ns(c.wake_ns.saturating_sub(h.origin_ns));
        }
        let tick = header.map_or(0, |h| h.tick);
        let t = match p.args.mode {
            Mode::Lockstep => tick as f64 * dt,
            Mode::Realtime => (c.wake_ns - start_ns) as f64 * 1e-9,
        };
        let stale = header.is_none_or(|h| c.wake_ns.saturating_sub(h.publish_ns) > stale_ns)
            && p.args.mode == Mode::Realtime;
        let cmd = driver.command_at(t);
        let mut h = lp.header(&c, tick, None, stale);
        h.origin_ns = u64::MAX; // marks "this sample is an origin": stamped at publish
        out.publish(h, |o| *o = cmd)?;
        lp.finish(
            &c,
            Outcome {
                stale_input: stale,
                step_error: false,
            },
        );
        if c.end {
            break;
        }
    }
    lp.close();
    Ok(())
}
