//! A restarted generator rejoins at the payload reference the controller tracked (its braking
//! hold), not at the measurement: a payload still swinging out of the brake must not become
//! the reference's motion. Without a tracked reference it rejoins at the measured pose.

use acts_config::Config;
use acts_generator::task::GeneratorTask;
use acts_kit::task::{Context, Latest, Out, Task};
use acts_kit::{Cycle, Mode};
use acts_shm_types::{Actuation, HapticCommand, PayloadReference, PlantState, Reference};
use nalgebra::{UnitQuaternion, Vector3};
use std::cell::RefCell;

/// Pitch rate of the swing (rad/s) and pitch (rad) the measurement shows at the restart: what
/// a payload does right after a brake (a campaign's restart saw 0.04 rad/s).
const SWING_RATE: f64 = 0.04;
const SWING_PITCH: f64 = 0.002;

/// The measured system at the restart: where the reference at rest stands, but pitched and
/// swinging; UAVs at their reference anchors.
fn swinging(cfg: &Config, at_rest: &Reference) -> PlantState {
    let mut x = PlantState::default();
    let s = &mut x.measured;
    let q = UnitQuaternion::from_euler_angles(0.0, SWING_PITCH, 0.0);
    s.payload_position = at_rest.position;
    s.payload_orientation = [q.w, q.i, q.j, q.k];
    s.payload_angular_velocity = [0.0, SWING_RATE, 0.0];
    let offset = Vector3::from(cfg.system.uav.anchor_offset);
    for c in 0..cfg.uavs() {
        s.uav_position[c] = (Vector3::from(at_rest.anchor[c]) - offset).into();
        s.uav_orientation[c] = [1.0, 0.0, 0.0, 0.0];
    }
    x.count = cfg.uavs() as u32;
    x.truth = x.measured;
    x
}

/// A generator's context in a 10 s session on one machine.
fn context(cfg: &Config, mode: Mode, rejoin: bool) -> Context<'_> {
    Context {
        config: cfg,
        mode,
        ticks: 10_000,
        rejoin,
        side: acts_shm_types::topology::Side::All,
    }
}

/// Restarts a generator into the swinging payload, with a fresh actuation whose controller held
/// the payload level and at rest where `held`, with none otherwise, and runs 1 s without
/// operator input; returns the largest pitch (deg) and pitch rate (rad/s) of its references.
fn rejoin_and_rest(held: bool) -> (f64, f64) {
    let cfg = Config::default();
    let at_rest = {
        let ctx = context(&cfg, Mode::Lockstep, false);
        let mut out = Out::<Reference>::default();
        GeneratorTask::new(&ctx).unwrap().start(&mut out).unwrap();
        out.sample
    };
    let ctx = context(&cfg, Mode::Lockstep, true);
    let mut g = GeneratorTask::new(&ctx).unwrap();
    let mut out = Out::<Reference>::default();
    g.start(&mut out).unwrap();
    let state = RefCell::new(swinging(&cfg, &at_rest));
    let command = RefCell::new(HapticCommand {
        device_ok: 1,
        ..Default::default()
    });
    let actuation = RefCell::new(Actuation {
        count: cfg.uavs() as u32,
        holding: 1,
        tracked: PayloadReference {
            position: at_rest.position,
            ..Default::default()
        },
        ..Default::default()
    });
    let (mut pitch, mut rate) = (0.0f64, 0.0f64);
    for tick in 5000..6000 {
        out.tick = tick;
        let act = if held {
            Latest::fresh_at(actuation.borrow(), tick - 1)
        } else {
            Latest::missing()
        };
        let inputs = (
            Latest::fresh_at(command.borrow(), tick),
            Latest::fresh_at(state.borrow(), tick),
            act,
        );
        g.step(&Cycle::at_tick(tick), &inputs, &mut out).unwrap();
        pitch = pitch.max(out.sample.rpy[1].abs().to_degrees());
        rate = rate.max(out.sample.angular_velocity[1].abs());
    }
    (pitch, rate)
}

#[test]
fn a_restart_rejoins_at_the_controllers_hold_not_at_the_swing() {
    let (pitch, rate) = rejoin_and_rest(true);
    assert!(pitch < 1e-9, "the reference pitched to {pitch} deg");
    assert!(rate < 1e-9, "the reference turned at {rate} rad/s");
}

#[test]
fn without_a_tracked_reference_the_restart_rejoins_at_the_measured_pose() {
    // The swing carries on in the reference and is braked by the shaping: the pitch grows
    // beyond the measured one before it stops.
    let (pitch, rate) = rejoin_and_rest(false);
    assert!(
        pitch > SWING_PITCH.to_degrees() + 0.05,
        "the reference stayed at {pitch} deg"
    );
    assert!(
        (rate - SWING_RATE).abs() < 1e-3,
        "rejoined turning at {rate} rad/s"
    );
}

#[test]
fn a_restart_before_any_plant_state_sends_nothing_to_act_on() {
    // The reference at rest stands at the config's initial pose, not where a running session
    // is: a restarted generator that has a command but no state yet withholds its output.
    let cfg = Config::default();
    let ctx = context(&cfg, Mode::Realtime, true);
    let mut g = GeneratorTask::new(&ctx).unwrap();
    let mut out = Out::<Reference>::default();
    g.start(&mut out).unwrap();
    let command = RefCell::new(HapticCommand {
        device_ok: 1,
        ..Default::default()
    });
    out.tick = 5000;
    let inputs = (
        Latest::fresh_at(command.borrow(), 5000),
        Latest::missing(),
        Latest::missing(),
    );
    g.hold(
        &Cycle::at_tick(5000),
        &inputs,
        &mut out,
        acts_kit::task::HoldCause::Inputs,
    )
    .unwrap();
    assert!(out.withhold, "a reference at rest went out");
    // The state comes: the next cycle rejoins at it and sends a reference again.
    let mut at = swinging(&cfg, &out.sample);
    at.measured.payload_position = [3.0, -2.0, 1.5];
    at.truth = at.measured;
    let state = RefCell::new(at);
    out.withhold = false;
    out.tick = 5001;
    let inputs = (
        Latest::fresh_at(command.borrow(), 5001),
        Latest::fresh_at(state.borrow(), 5001),
        Latest::missing(),
    );
    g.step(&Cycle::at_tick(5001), &inputs, &mut out).unwrap();
    assert!(!out.withhold);
    let p = Vector3::from(out.sample.position);
    assert!(
        (p - Vector3::new(3.0, -2.0, 1.5)).norm() < 1e-3,
        "rejoined at {p:?}, not at the measured payload"
    );
}
