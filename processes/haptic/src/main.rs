//! acts-haptic: the 1 kHz device loop. Reads the driver, maps it to the operator command
//! (Eq. 46), renders the force feedback (Eq. 47, through the energy tank), publishes the command
//! and measures the chain latency from its own command to the plant state that includes it.

use acts_config::Config;
use acts_haptic::driver::HapticDriver;
use acts_haptic::feedback::{FeedbackParams, ForceFeedback, MeasuredPayload};
use acts_haptic::mapping::{MappingParams, Mode as DeviceMode};
use acts_haptic::operator::{OperatorParams, VirtualOperator};
use acts_haptic::plugin::PluginDriver;
use acts_haptic::replay::Replay;
use acts_haptic::safety::{HapticLoop, SafetyParams};
use acts_haptic::script::ScriptDriver;
use acts_haptic::sim::{SimDevice, SimParams};
use acts_kit::clock::now_ns;
use acts_kit::cycle::Outcome;
use acts_kit::ipc::CONTROL_BUFFER;
use acts_kit::{Args, Input, InputPort, Mode, Process, Wake, topology};
use acts_shm_types::{HapticCommand, PlantState, service};
use nalgebra::Vector3;
use std::process::ExitCode;

fn main() -> ExitCode {
    acts_kit::main_with("haptic", run)
}

fn mapping(cfg: &Config) -> MappingParams {
    let h = &cfg.haptic;
    MappingParams {
        translation_scale: Vector3::repeat(h.translation_scale),
        rotation_scale: Vector3::repeat(h.rotation_scale),
        dead_band: h.dead_band_m,
        initial_mode: if h.operator.mode == "rotation" {
            DeviceMode::Rotation
        } else {
            DeviceMode::Translation
        },
        ..Default::default()
    }
}

fn feedback(cfg: &Config) -> FeedbackParams {
    let h = &cfg.haptic;
    FeedbackParams {
        dt: cfg.processes.haptic.period_us * 1e-6,
        k1: h.feedback_k1,
        k2_translation: h.feedback_k2_translation,
        k2_rotation: h.feedback_k2_rotation,
        max_force: h.force_max,
        tank_initial: h.tank_initial_j,
        tank_capacity: h.tank_capacity_j,
        ..Default::default()
    }
}

fn safety(cfg: &Config) -> SafetyParams {
    SafetyParams {
        dt: cfg.processes.haptic.period_us * 1e-6,
        stale_s: cfg.haptic.stale_ms * 1e-3,
        ..Default::default()
    }
}

/// The configured device driver, opened.
fn device(cfg: &Config) -> Result<Box<dyn HapticDriver>, String> {
    let h = &cfg.haptic;
    let mut d: Box<dyn HapticDriver> = match h.driver.as_str() {
        "sim" => {
            let o = &h.operator;
            let rotation = o.mode == "rotation";
            let waypoints: Vec<Vector3<f64>> = o
                .waypoints
                .iter()
                .map(|w| {
                    let v = Vector3::from(*w);
                    if rotation { v.map(f64::to_radians) } else { v }
                })
                .collect();
            let mut op = if rotation {
                OperatorParams::rotation(waypoints)
            } else {
                OperatorParams::translation(waypoints)
            };
            op.dt = cfg.processes.haptic.period_us * 1e-6;
            op.mapping = mapping(cfg);
            op.reaction_time = o.reaction_s;
            op.bandwidth_hz = o.bandwidth_hz;
            if let Some(r) = o.cruise_rate {
                op.cruise_rate = r;
            }
            op.block_time = o.block_s;
            op.min_shrink_time = o.min_shrink_s;
            op.max_shrink_time = op.max_shrink_time.max(o.min_shrink_s);
            if let Some(d) = o.moved_on {
                op.moved_on = if rotation { d.to_radians() } else { d };
            }
            let op = VirtualOperator::new(op).map_err(|e| format!("haptic.operator: {e}"))?;
            let sim = SimParams {
                dt: cfg.processes.haptic.period_us * 1e-6,
                ..Default::default()
            };
            Box::new(SimDevice::with_operator(sim, op).map_err(|e| format!("haptic sim: {e}"))?)
        }
        "plugin" => {
            let args = (!h.plugin_args.is_empty()).then_some(h.plugin_args.as_str());
            Box::new(PluginDriver::load_with_args(&h.plugin_path, args).map_err(|e| e.to_string())?)
        }
        other => return Err(format!("haptic.driver {other:?} has no device")),
    };
    d.open().map_err(|e| format!("haptic driver open: {e}"))?;
    Ok(d)
}

/// The operator commands of a recording for a session of `session_ticks` ticks.
fn recorded_commands(path: &str, session_ticks: u64) -> Result<Replay, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("haptic.replay_path {path:?}: {e}"))?;
    let r = Replay::from_recording(&bytes, session_ticks)
        .map_err(|e| format!("haptic.replay_path {path:?}: {e}"))?;
    if let Some(e) = &r.error {
        tracing::warn!("replay: {e}; replaying what was read");
    }
    if r.dropped > 0 {
        tracing::info!(
            dropped = r.dropped,
            "replay: commands after the session's last tick {session_ticks} are not replayed"
        );
    }
    tracing::info!(
        ticks = r.ticks(),
        "replaying the operator commands of {path}"
    );
    Ok(r)
}

fn run(args: Args) -> Result<(), String> {
    let p = Process::start("haptic", args, true)?;
    let cfg = &p.config;
    let state: Input<PlantState> = p.session.subscribe(service::PLANT_STATE, CONTROL_BUFFER)?;
    let mut out = p
        .session
        .publish::<HapticCommand>(service::HAPTIC_COMMAND, topology::HAPTIC_COMMAND_READERS)?;
    let stats = p.stats_output()?;

    // The script driver has no device: its force is what Eq. 47 would render, for the record.
    let mut script =
        (cfg.haptic.driver == "script").then(|| ScriptDriver::new(cfg.haptic.script.clone()));
    let replay = match cfg.haptic.driver.as_str() {
        "replay" => Some(recorded_commands(
            &cfg.haptic.replay_path,
            p.session_ticks(),
        )?),
        _ => None,
    };
    let script_feedback =
        ForceFeedback::new(feedback(cfg)).map_err(|e| format!("haptic feedback: {e}"))?;
    let mut device = match (&script, &replay) {
        (Some(_), _) | (_, Some(_)) => None,
        _ => Some(
            HapticLoop::new(device(cfg)?, mapping(cfg), feedback(cfg), safety(cfg))
                .map_err(|e| format!("haptic loop: {e}"))?,
        ),
    };
    p.barrier(&[&out, &stats], &[&state])?;

    let axes = mapping(cfg).axes;
    let dt = cfg.plant.dt;
    let stale_ns = (cfg.haptic.stale_ms * 1e6) as u64;
    let mut lp = p.cycle_loop(p.timed_or(&state, false), vec![&state], stats);
    let start_ns = now_ns();
    let mut last_origin_seq = None;
    let mut faults_logged = 0u64;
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
        let age_s = header.map(|h| c.wake_ns.saturating_sub(h.publish_ns) as f64 * 1e-9);
        // In lockstep the state is always the current tick's: never stale.
        let age_s = if p.args.mode == Mode::Lockstep {
            age_s.map(|_| 0.0)
        } else {
            age_s
        };
        let stale = p.args.mode == Mode::Realtime
            && header.is_none_or(|h| c.wake_ns.saturating_sub(h.publish_ns) > stale_ns);
        let mut fault = false;
        let cmd = if let Some(r) = replay.as_ref() {
            r.command(tick)
        } else if let Some(s) = script.as_mut() {
            let t = match p.args.mode {
                Mode::Lockstep => tick as f64 * dt,
                Mode::Realtime => (c.wake_ns - start_ns) as f64 * 1e-9,
            };
            let mut cmd = s.command_at(t);
            let measured = state.with(|x, _| MeasuredPayload::from_system(&x.measured));
            let f = script_feedback.eq47(&cmd, measured.as_ref(), &Vector3::zeros());
            cmd.feedback_force = f.into();
            cmd.feedback_force_world = (axes * f).into();
            cmd
        } else if let Some(d) = device.as_mut() {
            let o = state
                .with(|x, _| d.cycle(Some(&x.measured), age_s))
                .unwrap_or_else(|| d.cycle(None, None));
            if o.fault.is_some() {
                fault = true;
                faults_logged += 1;
                if faults_logged <= 5 || faults_logged.is_power_of_two() {
                    tracing::warn!(tick, fault = ?o.fault, count = faults_logged, "driver fault: zero command and force");
                }
            }
            let mut cmd = o.command;
            cmd.feedback_force_world = (axes * o.force).into();
            cmd
        } else {
            HapticCommand::default()
        };
        let mut h = lp.header(&c, tick, None, stale);
        h.origin_ns = u64::MAX; // this sample starts a chain: stamped at publish
        out.publish(h, |o| *o = cmd)?;
        lp.finish(&c, Outcome::new(stale, fault));
        if c.end {
            break;
        }
    }
    if let Some(d) = device.as_mut() {
        let _ = d.driver_mut().write_force(&Vector3::zeros());
        let _ = d.driver_mut().close();
    }
    lp.close();
    Ok(())
}
