//! The generator process as a task: operator command and plant state in, reference out.
//!
//! Safe state: a stale or invalid operator command (or one the device flagged as not valid)
//! counts as no input, so the generator keeps shaping toward a held payload; a failed step
//! republishes the last good reference.

use crate::generator::Generator;
use acts_kit::task::{Context, Fault, HoldCause, Inputs, Out, Task};
use acts_kit::{Cycle, Input};
use acts_shm_types::topology::{self, ProcessSpec};
use acts_shm_types::{HapticCommand, PlantState, Reference};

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
}

impl GeneratorTask {
    /// Steps with `cmd`; on failure `out` keeps the last good reference.
    fn advance(
        &mut self,
        cmd: &HapticCommand,
        state: Option<&PlantState>,
        out: &mut Out<Reference>,
    ) -> Result<(), Fault<GeneratorError>> {
        if self.rejoin
            && let Some(x) = state
        {
            self.generator
                .rejoin(&x.measured)
                .map_err(|e| Fault::Recoverable(GeneratorError::Step(e)))?;
            self.rejoin = false;
            tracing::info!(tick = out.tick, "rejoined the session at the measured pose");
        }
        let mut next = out.sample;
        self.generator
            .step(cmd, &mut next)
            .map_err(|e| Fault::Recoverable(GeneratorError::Step(e)))?;
        out.sample = next;
        Ok(())
    }
}

impl Task for GeneratorTask {
    const SPEC: &'static ProcessSpec = &topology::GENERATOR;
    type Inputs = (Input<HapticCommand>, Input<PlantState>);
    type Output = Reference;
    type Error = GeneratorError;

    fn new(ctx: &Context) -> Result<Self, Self::Error> {
        let cfg = ctx.config;
        Ok(Self {
            generator: Generator::from_config(cfg)?,
            // A command older than this is not the operator's any more.
            stale_ns: (cfg.processes.generator.stale_ms * 1e6) as u64,
            rejoin: ctx.rejoin,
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
        _: &Cycle,
        (command, state): &Inputs<'_, Self>,
        out: &mut Out<Reference>,
    ) -> Result<(), Fault<Self::Error>> {
        let cmd = match command.get() {
            Some(c) if c.device_ok != 0 => *c,
            _ => HapticCommand::default(),
        };
        self.advance(&cmd, state.get(), out)
    }

    fn hold(
        &mut self,
        _: &Cycle,
        (_, state): &Inputs<'_, Self>,
        out: &mut Out<Reference>,
        cause: HoldCause,
    ) -> Result<(), Fault<Self::Error>> {
        match cause {
            // No operator input: the payload is held where it is.
            HoldCause::Inputs => self.advance(&HapticCommand::default(), state.get(), out),
            HoldCause::StepFailed => Ok(()),
        }
    }
}
