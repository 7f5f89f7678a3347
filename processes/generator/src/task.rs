//! The generator process as a task: operator command and plant state in, reference out.
//!
//! Safe state: a stale or invalid operator command is replaced by the last valid one for
//! `generator.hold_ms` (plant ticks), then counts as no input, so the generator keeps shaping
//! toward a held payload; one the device flagged as not valid counts as no input at once. A
//! failed step republishes the last good reference.
//!
//! Rejoin: whenever the controller has not been using our references, the reference restarts
//! from what the vehicles were last asked to do ([`Generator::rejoin`]), so that the
//! references the controller gets again continue it instead of jumping back to where ours
//! stood:
//! - after a restart (`--rejoin`), and in realtime after a gap between our cycles longer than
//!   the controller's stale limit (we were stopped; the controller braked to a hold on its
//!   own): from the payload reference the controller tracked, which the latest actuation
//!   carries (however old: a machine-wide stall delays the controller too), unless the plant
//!   holds on its own; from the measured system otherwise;
//! - while the plant reports its actuation stale (the controller stopped; the vehicles' own
//!   on-board hold flies them), every cycle: from the measured system.

use crate::generator::Generator;
use acts_kit::task::{Context, Fault, HoldCause, Inputs, Latest, Out, Task};
use acts_kit::{Cycle, Input, Mode};
use acts_shm_types::topology::{self, ProcessSpec};
use acts_shm_types::{Actuation, FLAG_STALE_INPUT, HapticCommand, PlantState, Reference};

#[derive(Debug, thiserror::Error)]
pub enum GeneratorError {
    #[error(transparent)]
    Setup(#[from] crate::generator::GeneratorError),
    #[error("generator step: {0}")]
    Step(#[from] crate::generator::StepError),
}

pub struct GeneratorTask {
    generator: Generator,
    stale_ns: u64,
    /// Restarted into a running session: join from the first plant state.
    rejoin: bool,
    /// Realtime: a gap between cycles longer than this (the controller's stale limit) means
    /// our references went unused. None in lockstep, where wall-time gaps mean nothing.
    unused_after_ns: Option<u64>,
    last_wake_ns: Option<u64>,
    /// The last cycle rejoined because the plant held (logged once per episode).
    following_hold: bool,
    /// The last valid operator command and the plant tick it was used at.
    last_command: Option<(HapticCommand, u64)>,
    /// Plant ticks a stale or invalid command is replaced by `last_command`.
    hold_ticks: u64,
}

/// Why this cycle rejoins, if it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rejoin {
    Restart,
    Gap,
    PlantHold,
}

impl GeneratorTask {
    fn rejoin_cause(&mut self, c: &Cycle, plant_held: bool) -> Option<Rejoin> {
        let gap = match (self.unused_after_ns, self.last_wake_ns) {
            (Some(limit), Some(t)) => c.wake_ns.saturating_sub(t) > limit,
            _ => false,
        };
        self.last_wake_ns = Some(c.wake_ns);
        if self.rejoin {
            Some(Rejoin::Restart)
        } else if plant_held {
            Some(Rejoin::PlantHold)
        } else if gap {
            Some(Rejoin::Gap)
        } else {
            None
        }
    }

    /// Steps with `cmd`; on failure `out` keeps the last good reference.
    fn advance(
        &mut self,
        c: &Cycle,
        cmd: &HapticCommand,
        state: &Latest<'_, PlantState>,
        actuation: &Latest<'_, Actuation>,
        out: &mut Out<Reference>,
    ) -> Result<(), Fault<GeneratorError>> {
        if self.rejoin && state.get().is_none() {
            // Restarted before any plant state: nothing to rejoin from, and the reference at
            // rest (the config's initial pose) is not where the session is. Send nothing the
            // controller would act on; it holds until we rejoin.
            out.withhold = true;
            return Ok(());
        }
        let plant_held = state
            .header
            .is_some_and(|h| h.flags & FLAG_STALE_INPUT != 0);
        let cause = self.rejoin_cause(c, plant_held);
        if let Some(cause) = cause
            && let Some(x) = state.get()
        {
            // While the plant takes actuation, the latest is what the vehicles fly, however
            // old (a machine-wide stall delays the controller too); once the plant holds on
            // its own, only the measurement is.
            let tracked = match cause {
                Rejoin::Restart | Rejoin::Gap if !plant_held => actuation.get().map(|a| &a.tracked),
                _ => None,
            };
            self.generator
                .rejoin(&x.measured, tracked, cause == Rejoin::Restart)
                .map_err(|e| Fault::Recoverable(GeneratorError::Step(e)))?;
            self.rejoin = false;
            let at = if tracked.is_some() {
                "the controller's reference"
            } else {
                "the measured pose"
            };
            match cause {
                Rejoin::Restart => {
                    tracing::info!(tick = out.tick, "rejoined the session at {at}")
                }
                Rejoin::Gap => tracing::warn!(
                    tick = out.tick,
                    "our references went unused (a gap in our cycles): rejoined at {at}"
                ),
                Rejoin::PlantHold if !self.following_hold => tracing::warn!(
                    tick = out.tick,
                    "the vehicles hold on their own (actuation stale): following the measured pose"
                ),
                Rejoin::PlantHold => {}
            }
        }
        self.following_hold = cause == Some(Rejoin::PlantHold);
        // The measured system feeds the avoidance while it is fresh and the vehicles take our
        // references (not while they hold on their own, or at a rejoin's first cycle).
        let measured = state
            .get()
            .filter(|_| cause.is_none() && !plant_held)
            .map(|x| &x.measured);
        let mut next = out.sample;
        self.generator
            .step_measured(cmd, measured, &mut next)
            .map_err(|e| Fault::Recoverable(GeneratorError::Step(e)))?;
        out.sample = next;
        Ok(())
    }
}

impl Task for GeneratorTask {
    const SPEC: &'static ProcessSpec = &topology::GENERATOR;
    type Inputs = (Input<HapticCommand>, Input<PlantState>, Input<Actuation>);
    type Output = Reference;
    type Error = GeneratorError;

    fn new(ctx: &Context) -> Result<Self, Self::Error> {
        let cfg = ctx.config;
        Ok(Self {
            generator: Generator::from_config(cfg)?,
            // A command older than this is not the operator's any more.
            stale_ns: (cfg.processes.generator.stale_ms * 1e6) as u64,
            rejoin: ctx.rejoin,
            unused_after_ns: match ctx.mode {
                Mode::Realtime => Some((cfg.processes.controller.stale_ms * 1e6) as u64),
                Mode::Lockstep => None,
            },
            last_wake_ns: None,
            following_hold: false,
            last_command: None,
            hold_ticks: (cfg.generator.hold_ms * 1e-3 / cfg.plant.dt).round() as u64,
        })
    }

    fn start(&mut self, out: &mut Out<Reference>) -> Result<(), Self::Error> {
        // The reference at rest, before any command.
        self.generator
            .step(&HapticCommand::default(), &mut out.sample)
            .map_err(GeneratorError::Step)
    }

    fn stale_after_ns(&self, input: usize) -> u64 {
        if input == 0 { self.stale_ns } else { u64::MAX }
    }

    fn step(
        &mut self,
        c: &Cycle,
        (command, state, actuation): &Inputs<'_, Self>,
        out: &mut Out<Reference>,
    ) -> Result<(), Fault<Self::Error>> {
        let cmd = match command.get() {
            Some(c) if c.device_ok != 0 => *c,
            _ => HapticCommand::default(),
        };
        self.last_command = Some((cmd, out.tick));
        self.advance(c, &cmd, state, actuation, out)
    }

    fn hold(
        &mut self,
        c: &Cycle,
        (_, state, actuation): &Inputs<'_, Self>,
        out: &mut Out<Reference>,
        cause: HoldCause,
    ) -> Result<(), Fault<Self::Error>> {
        match cause {
            // The last command for a while, then no operator input: the payload is held.
            HoldCause::Inputs => {
                let cmd = match self.last_command {
                    Some((cmd, tick)) if out.tick.saturating_sub(tick) <= self.hold_ticks => cmd,
                    _ => HapticCommand::default(),
                };
                self.advance(c, &cmd, state, actuation, out)
            }
            HoldCause::StepFailed => Ok(()),
        }
    }
}
