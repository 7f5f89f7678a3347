//! The controller process as a task: reference and measured state in, actuation out.
//!
//! Safe state: while the plant state is stale (realtime) or a step fails, the last good
//! actuation is held for `controller.hold_ms`, then every UAV hovers level
//! ([`ClosedLoop::safe_state`]).

use crate::closed_loop::{ClosedLoop, StepError};
use acts_kit::task::{Context, Fault, HoldCause, Inputs, Out, Task};
use acts_kit::{Cycle, Input};
use acts_shm_types::topology::{self, ProcessSpec};
use acts_shm_types::{Actuation, PlantState, Reference};

#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error(transparent)]
    Setup(#[from] crate::closed_loop::ControllerError),
    #[error("controller step: {0}")]
    Step(#[from] StepError),
    #[error("a fresh input without a sample")]
    MissingInput,
}

pub struct ControllerTask {
    ctrl: ClosedLoop,
    safe: Actuation,
    hold_ns: u64,
    /// Wake time of the last cycle whose step succeeded.
    last_ok_ns: Option<u64>,
}

impl Task for ControllerTask {
    const SPEC: &'static ProcessSpec = &topology::CONTROLLER;
    type Inputs = (Input<Reference>, Input<PlantState>);
    type Output = Actuation;
    type Error = ControllerError;

    fn new(ctx: &Context) -> Result<Self, Self::Error> {
        let cfg = ctx.config;
        let ctrl = ClosedLoop::from_config(cfg)?;
        let mut safe = Actuation::default();
        ctrl.safe_state(cfg, &mut safe);
        Ok(Self {
            ctrl,
            safe,
            hold_ns: (cfg.controller.hold_ms * 1e6) as u64,
            last_ok_ns: None,
        })
    }

    fn stale_after_ns(&self, input: usize) -> u64 {
        // The state must be recent; the reference paces the controller.
        if input == 1 { self.hold_ns } else { u64::MAX }
    }

    fn step(
        &mut self,
        c: &Cycle,
        (reference, state): &Inputs<'_, Self>,
        out: &mut Out<Actuation>,
    ) -> Result<(), Fault<Self::Error>> {
        let (Some(r), Some(x)) = (reference.get(), state.get()) else {
            return Err(Fault::Recoverable(ControllerError::MissingInput));
        };
        let mut a = Actuation::default();
        self.ctrl
            .step(r, &x.measured, &mut a)
            .map_err(|e| Fault::Recoverable(e.into()))?;
        out.sample = a;
        self.last_ok_ns = Some(c.wake_ns);
        Ok(())
    }

    fn hold(
        &mut self,
        c: &Cycle,
        _: &Inputs<'_, Self>,
        out: &mut Out<Actuation>,
        _: HoldCause,
    ) -> Result<(), Fault<Self::Error>> {
        // The last good actuation, then the safe state.
        if self
            .last_ok_ns
            .is_none_or(|t| c.wake_ns.saturating_sub(t) > self.hold_ns)
        {
            out.sample = self.safe;
        }
        Ok(())
    }
}
