//! The controller process as a task: reference and measured state in, actuation out.
//!
//! Safe states:
//! - references stale or invalid, plant state fresh: the controller keeps controlling, closed
//!   loop, toward the last valid reference brought to rest within the shaping's acceleration
//!   bounds ([`BrakingReference`]), timed by the plant ticks since that reference. In realtime
//!   the plant state paces it while references are silent (the topology's fallback). Every
//!   actuation carries the payload reference it tracked (`tracked`, `holding`): a generator
//!   that resumes or restarts continues from it, so references return without a jump.
//! - plant state stale (realtime), missing or invalid, or a step failed: the last good
//!   actuation is held for `controller.hold_ms`; then the controller withholds its output
//!   (`Out::withhold`: without a state it has nothing to command), so the vehicles fly their
//!   on-board hold on their own state, as real vehicles do when offboard commands stop. The
//!   withheld sample carries level hover thrust ([`ClosedLoop::safe_state`]) for the record.

use crate::brake::BrakingReference;
use crate::closed_loop::{ClosedLoop, StepError};
use acts_kit::task::{Context, Fault, HoldCause, Inputs, Out, Task};
use acts_kit::{Cycle, Input};
use acts_shm_types::topology::{self, ProcessSpec};
use acts_shm_types::{Actuation, PayloadReference, PlantState, Reference};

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
    /// Cycles (one per plant tick) the last good actuation is held for.
    hold_cycles: u64,
    /// An input older than this is stale (realtime): the controller holds.
    stale_ns: u64,
    /// Index of the last cycle whose step succeeded.
    last_ok_cycle: Option<u64>,
    /// The last valid reference, braking: what a hold tracks, and the plant tick it was for.
    held: Option<(BrakingReference, u64)>,
    /// Acceleration bounds of the braking (the shaping's, `limits`).
    a_max: f64,
    alpha_max: f64,
    /// Cable lengths (m) and the cable directions' deceleration bound (rad/s^2): the braking
    /// of the internal motions.
    rho: [f64; acts_shm_types::MAX_UAVS],
    cable_alpha_max: f64,
    /// Plant step (s): converts ticks to time.
    dt: f64,
}

impl ControllerTask {
    fn control(
        &mut self,
        c: &Cycle,
        r: &Reference,
        x: &PlantState,
        holding: bool,
        out: &mut Out<Actuation>,
    ) -> Result<(), Fault<ControllerError>> {
        let mut a = Actuation::default();
        self.ctrl
            .step(r, &x.measured, &mut a)
            .map_err(|e| Fault::Recoverable(e.into()))?;
        a.holding = u32::from(holding);
        a.tracked = PayloadReference {
            position: r.position,
            rpy: r.rpy,
            velocity: r.velocity,
            angular_velocity: r.angular_velocity,
            acceleration: r.acceleration,
            angular_acceleration: r.angular_acceleration,
        };
        out.sample = a;
        self.last_ok_cycle = Some(c.index);
        Ok(())
    }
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
            hold_cycles: (cfg.controller.hold_ms * 1e-3 / cfg.plant.dt).round() as u64,
            stale_ns: (cfg.processes.controller.stale_ms * 1e6) as u64,
            last_ok_cycle: None,
            held: None,
            a_max: cfg.limits.acceleration_max,
            alpha_max: cfg.limits.angular_acceleration_max,
            rho: core::array::from_fn(|i| {
                if i < cfg.uavs() {
                    cfg.system.formation.cable_length_of(i)
                } else {
                    0.0
                }
            }),
            cable_alpha_max: cfg.limits.elevation_acceleration_max,
            dt: cfg.plant.dt,
        })
    }

    fn stale_after_ns(&self, _: usize) -> u64 {
        self.stale_ns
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
        self.held = None;
        self.control(c, r, x, false, out)
    }

    fn hold(
        &mut self,
        c: &Cycle,
        (reference, state): &Inputs<'_, Self>,
        out: &mut Out<Actuation>,
        cause: HoldCause,
    ) -> Result<(), Fault<Self::Error>> {
        // A usable state and a reference seen before: brake it to rest, closed loop.
        if cause == HoldCause::Inputs
            && let Some(x) = state.fresh()
            && let Some(r) = reference.get()
        {
            let r_tick = reference.header.map_or(0, |h| h.tick);
            let (a_max, alpha_max) = (self.a_max, self.alpha_max);
            let (rho, cable_alpha) = (self.rho, self.cable_alpha_max);
            let (brake, from_tick) = *self.held.get_or_insert_with(|| {
                let b = BrakingReference::engage(r, a_max, alpha_max).with_cables(rho, cable_alpha);
                (b, r_tick)
            });
            let x_tick = state.header.map_or(from_tick, |h| h.tick);
            let held = brake.reference_at(x_tick.saturating_sub(from_tick) as f64 * self.dt);
            return self.control(c, &held, x, true, out);
        }
        // The last good actuation, then nothing to command: the on-board hold takes over.
        if self
            .last_ok_cycle
            .is_none_or(|k| c.index.saturating_sub(k) > self.hold_cycles)
        {
            out.sample = self.safe;
            out.withhold = true;
        }
        Ok(())
    }
}
