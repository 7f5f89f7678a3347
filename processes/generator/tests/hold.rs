//! The generator's hold on a stale or invalid operator command: the last valid command for
//! `generator.hold_ms`, then none (the shaping brakes the payload to rest).

use acts_config::Config;
use acts_generator::task::GeneratorTask;
use acts_kit::task::{Context, HoldCause, Latest, Out, Task};
use acts_kit::{Cycle, Mode};
use acts_shm_types::{HapticCommand, PlantState, Reference};
use std::cell::RefCell;

#[test]
fn a_lost_command_is_held_for_hold_ms_then_the_payload_brakes() {
    let cfg = Config::default();
    let ctx = Context {
        config: &cfg,
        mode: Mode::Lockstep,
        ticks: 10_000,
        rejoin: false,
        side: acts_shm_types::topology::Side::All,
    };
    let mut g = GeneratorTask::new(&ctx).unwrap();
    let mut out = Out::<Reference>::default();
    g.start(&mut out).unwrap();
    let state = RefCell::new(PlantState::default());
    let push = RefCell::new(HapticCommand {
        velocity: [0.4, 0.0, 0.0],
        device_ok: 1,
        ..Default::default()
    });
    // 3 s of a steady push: the reference cruises at 0.4 m/s.
    let mut tick = 0;
    while tick < 3000 {
        out.tick = tick;
        let inputs = (
            Latest::fresh_at(push.borrow(), tick),
            Latest::fresh_at(state.borrow(), tick),
            Latest::missing(),
        );
        g.step(&Cycle::at_tick(tick), &inputs, &mut out).unwrap();
        tick += 1;
    }
    let cruise = out.sample.velocity[0];
    assert!((cruise - 0.4).abs() < 1e-3, "cruising at {cruise} m/s");
    // The command stops coming (the haptic process restarts): held for hold_ms = 100 ms.
    let hold = (cfg.generator.hold_ms * 1e-3 / cfg.plant.dt) as u64;
    let mut speeds = Vec::new();
    for _ in 0..hold + 400 {
        out.tick = tick;
        let inputs = (
            Latest::missing(),
            Latest::fresh_at(state.borrow(), tick),
            Latest::missing(),
        );
        g.hold(&Cycle::at_tick(tick), &inputs, &mut out, HoldCause::Inputs)
            .unwrap();
        speeds.push(out.sample.velocity[0]);
        tick += 1;
    }
    let held = speeds[hold as usize - 1];
    assert!(
        (held - cruise).abs() < 1e-5,
        "braked while holding: {held} m/s"
    );
    // Then no input: the shaping brakes within its bound (0.5 m/s^2: 0.2 m/s in 0.4 s).
    let end = *speeds.last().unwrap();
    assert!(end < cruise - 0.05, "still cruising at {end} m/s");
    assert!(
        end > cruise - cfg.limits.acceleration_max * 0.4 - 1e-6,
        "{end} m/s"
    );
}
