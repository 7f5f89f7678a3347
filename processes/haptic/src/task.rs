//! The haptic process as a task: the 1 kHz device loop. Plant state in, operator command out.
//!
//! One of three sources makes the command each cycle:
//! - a device (simulated operator or plugin) through [`HapticLoop`]: Eq. 46 mapping, Eq. 47
//!   feedback through the energy tank, and the safety monitor;
//! - the script driver: commands from the config's script, with the force a device would
//!   render (Eq. 47 through the same force limit and energy tank);
//! - the replay driver: the operator commands of a recording, tick by tick.
//!
//! Safe state: a stale plant state fades the rendered force (the safety monitor's stale limit);
//! a driver fault zeroes the command and the force. In realtime a device also gets the read
//! budget and the watchdog thread (`haptic.read_budget_ms`, `haptic.watchdog_ms`); in lockstep
//! the loop waits for the plant by design and wall time must not change the session.
//!
//! On one machine with an impaired `[link]`, the state the source sees and the command it
//! sends pass through [`EmulatedLink`] (what the bridges do when the session is split).

use crate::driver::HapticDriver;
use crate::feedback::{ForceFeedback, MeasuredPayload};
use crate::link::EmulatedLink;
use crate::replay::Replay;
use crate::safety::HapticLoop;
use crate::script::ScriptDriver;
use crate::setup::{feedback, mapping, open_device, recorded_commands, safety, watchdog};
use acts_config::HapticDriver as Driver;
use acts_kit::clock::now_ns;
use acts_kit::task::{Context, Fault, HoldCause, Inputs, Latest, Out, Task};
use acts_kit::{Cycle, Input, Mode};
use acts_shm_types::topology::{self, ProcessSpec, Side};
use acts_shm_types::{HapticCommand, PlantState, SystemState};
use nalgebra::{Matrix3, Vector3};

#[derive(Debug, thiserror::Error)]
pub enum HapticError {
    #[error(transparent)]
    Setup(#[from] crate::setup::SetupError),
    #[error("haptic parameters: {0}")]
    Params(#[from] crate::driver::ParamError),
    #[error("driver fault: {0:?}; zero command and force")]
    Driver(crate::safety::Fault),
    #[error(transparent)]
    Watchdog(#[from] crate::watchdog::WatchdogError),
}

enum Source {
    Device(Box<HapticLoop<Box<dyn HapticDriver>>>),
    Script {
        script: ScriptDriver,
        feedback: ForceFeedback,
    },
    Replay(Replay),
}

pub struct HapticTask {
    source: Source,
    /// Device axes to world axes.
    axes: Matrix3<f64>,
    mode: Mode,
    dt: f64,
    start_ns: u64,
    /// A plant state older than this fades the force (the safety monitor's limit).
    stale_ns: u64,
    /// `[link]` emulated on one machine; `None` when clean or split (the bridges do it).
    link: Option<EmulatedLink>,
}

impl HapticTask {
    /// This cycle's command into `out`; a driver fault leaves the zeroed command there.
    fn cycle(
        &mut self,
        c: &Cycle,
        state: &Latest<'_, PlantState>,
        out: &mut Out<HapticCommand>,
    ) -> Result<(), Fault<HapticError>> {
        let tick = out.tick;
        let dt_ns = (self.dt * 1e9).round() as u64;
        let now_ns = match self.mode {
            Mode::Lockstep => tick * dt_ns,
            Mode::Realtime => c.wake_ns,
        };
        // The round trip the station measures: through the emulated link, or from the stamp
        // of the command the newest state carries (on our clock, whatever crossed between).
        let round_trip_ns = match (&self.link, self.mode) {
            (Some(l), _) => l.round_trip_ns() + dt_ns,
            (None, Mode::Realtime) => state
                .header
                .filter(|h| h.origin_ns > 0)
                .map_or(dt_ns, |h| c.wake_ns.saturating_sub(h.origin_ns)),
            (None, Mode::Lockstep) => dt_ns,
        };
        // What the station sees: the plant's state, through the emulated link if there is one.
        // In lockstep the state is always the current tick's.
        let (seen, age_ns, fresh): (Option<&SystemState>, Option<u64>, bool) = match &mut self.link
        {
            None => (
                state.get().map(|x| &x.measured),
                match self.mode {
                    Mode::Lockstep => state.age_ns.map(|_| 0),
                    Mode::Realtime => state.age_ns,
                },
                state.is_fresh(),
            ),
            Some(l) => {
                let newest = state
                    .get()
                    .zip(state.header)
                    .map(|(x, h)| (&x.measured, h.seq));
                match l.state_at(now_ns, newest) {
                    Some((s, age)) => (Some(s), Some(age), age <= self.stale_ns),
                    None => (None, None, false),
                }
            }
        };
        let mut fault = None;
        let cmd = match &mut self.source {
            // The recorded command of this tick, as it was; none recorded: no input.
            Source::Replay(r) => r.command(tick),
            Source::Script { script, feedback } => {
                let t = match self.mode {
                    Mode::Lockstep => tick as f64 * self.dt,
                    Mode::Realtime => c.wake_ns.saturating_sub(self.start_ns) as f64 * 1e-9,
                };
                let mut cmd = script.command_at(t);
                let measured = seen.map(MeasuredPayload::from_system);
                // What a device would render: Eq. 47 saturated and through the tank, faded
                // to zero while the plant state is stale (a scripted device does not move).
                let gain = if fresh { 1.0 } else { 0.0 };
                let f = feedback
                    .render(&cmd, measured.as_ref(), &Vector3::zeros(), gain)
                    .force;
                cmd.feedback_force = f.into();
                cmd.feedback_force_world = (self.axes * f).into();
                cmd.tank_injected_j = feedback.tank().injected();
                cmd.tank_bound_j = feedback.tank().bound();
                cmd
            }
            Source::Device(d) => {
                d.set_round_trip(round_trip_ns as f64 * 1e-9);
                let o = d.cycle(seen, age_ns.map(|a| a as f64 * 1e-9));
                let mut cmd = o.command;
                cmd.feedback_force_world = (self.axes * o.force).into();
                let tank = d.feedback().tank();
                cmd.tank_injected_j = tank.injected();
                cmd.tank_bound_j = tank.bound();
                fault = o.fault; // the command is zeroed by the safety layer
                cmd
            }
        };
        // What the vehicle gets: through the link, nothing until the first command is through.
        out.sample = match &mut self.link {
            None => cmd,
            Some(l) => match l.command_at(now_ns, &cmd) {
                Some(through) => *through,
                None => {
                    out.withhold = true;
                    HapticCommand::default()
                }
            },
        };
        match fault {
            Some(f) => Err(Fault::Recoverable(HapticError::Driver(f))),
            None => Ok(()),
        }
    }
}

impl Task for HapticTask {
    const SPEC: &'static ProcessSpec = &topology::HAPTIC;
    type Inputs = (Input<PlantState>,);
    type Output = HapticCommand;
    type Error = HapticError;

    fn new(ctx: &Context) -> Result<Self, Self::Error> {
        let cfg = ctx.config;
        let source = match cfg.haptic.driver {
            Driver::Script => Source::Script {
                script: ScriptDriver::new(cfg.haptic.script.clone()),
                feedback: ForceFeedback::new(feedback(cfg))?,
            },
            Driver::Replay => {
                Source::Replay(recorded_commands(&cfg.haptic.replay_path, ctx.ticks)?)
            }
            Driver::Sim | Driver::Plugin => {
                let realtime = ctx.mode == Mode::Realtime;
                let mut l = HapticLoop::new(
                    open_device(cfg, ctx.rejoin, realtime)?,
                    mapping(cfg),
                    feedback(cfg),
                    safety(cfg, realtime),
                )?;
                if ctx.rejoin {
                    l.continue_session();
                }
                if realtime {
                    let can_cut = l.start_watchdog(watchdog(cfg))?;
                    tracing::info!(
                        watchdog_ms = cfg.haptic.watchdog_ms,
                        read_budget_ms = cfg.haptic.read_budget_ms,
                        can_cut,
                        "haptic device watchdog running"
                    );
                }
                Source::Device(Box::new(l))
            }
        };
        Ok(Self {
            source,
            axes: mapping(cfg).axes,
            mode: ctx.mode,
            dt: cfg.plant.dt,
            start_ns: now_ns(),
            stale_ns: (cfg.haptic.stale_ms * 1e6) as u64,
            link: match ctx.side {
                Side::All => EmulatedLink::new(&cfg.link, cfg.seed, 1.0 / cfg.plant.dt),
                Side::Station | Side::Vehicle => None,
            },
        })
    }

    fn start(&mut self, _: &mut Out<HapticCommand>) -> Result<(), Self::Error> {
        self.start_ns = now_ns();
        Ok(())
    }

    fn stale_after_ns(&self, _: usize) -> u64 {
        self.stale_ns
    }

    fn step(
        &mut self,
        c: &Cycle,
        (state,): &Inputs<'_, Self>,
        out: &mut Out<HapticCommand>,
    ) -> Result<(), Fault<Self::Error>> {
        self.cycle(c, state, out)
    }

    fn hold(
        &mut self,
        c: &Cycle,
        (state,): &Inputs<'_, Self>,
        out: &mut Out<HapticCommand>,
        cause: HoldCause,
    ) -> Result<(), Fault<Self::Error>> {
        match cause {
            // The device loop fades the force on a stale state by itself; it still runs.
            HoldCause::Inputs => self.cycle(c, state, out),
            // The faulted cycle already published a zero command.
            HoldCause::StepFailed => Ok(()),
        }
    }

    fn stop(&mut self) {
        if let Source::Device(d) = &mut self.source {
            // First: the gap until the device is closed is no stall.
            if let Some(w) = d.stop_watchdog() {
                let longest_gap_ms = w.longest_gap_ns as f64 * 1e-6;
                if w.trips > 0 {
                    tracing::warn!(
                        trips = w.trips,
                        longest_gap_ms,
                        "haptic watchdog: the device loop stalled and the force was cut"
                    );
                } else {
                    tracing::info!(longest_gap_ms, "haptic watchdog: no stall");
                }
            }
            let c = d.safety().counts();
            if c.frozen + c.time_reversed + c.slow_reads + c.watchdog > 0 {
                tracing::warn!(
                    frozen = c.frozen,
                    time_reversed = c.time_reversed,
                    slow_reads = c.slow_reads,
                    watchdog = c.watchdog,
                    "haptic device cycles refused"
                );
            }
            let _ = d.driver_mut().write_force(&Vector3::zeros());
            let _ = d.driver_mut().close();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_config::Config;

    fn device_task(mode: Mode) -> HapticTask {
        let mut config = Config::default();
        config.haptic.driver = Driver::Sim;
        config.haptic.read_budget_ms = 0.4;
        config.haptic.frozen_ms = 5.0;
        let ctx = Context {
            config: &config,
            mode,
            ticks: 1000,
            rejoin: false,
            side: acts_shm_types::topology::Side::All,
        };
        HapticTask::new(&ctx).unwrap()
    }

    fn device(t: &mut HapticTask) -> &mut HapticLoop<Box<dyn HapticDriver>> {
        match &mut t.source {
            Source::Device(d) => d,
            _ => panic!("not a device source"),
        }
    }

    #[test]
    fn only_realtime_devices_get_the_wall_clock_checks() {
        let mut rt = device_task(Mode::Realtime);
        let d = device(&mut rt);
        let w = d.watchdog().expect("a watchdog in realtime");
        assert!(w.can_cut, "the sim device has a cutoff");
        assert_eq!(d.safety().params().read_budget_s, Some(0.4e-3));
        assert_eq!(d.safety().params().frozen_s, 5e-3);
        // stop() joins it before the device closes.
        rt.stop();
        assert!(device(&mut rt).watchdog().is_none());

        let mut ls = device_task(Mode::Lockstep);
        let d = device(&mut ls);
        assert!(d.watchdog().is_none());
        assert_eq!(d.safety().params().read_budget_s, None);
        assert_eq!(d.safety().params().frozen_s, 5e-3);
    }
}
