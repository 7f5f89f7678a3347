//! The plant process as a task: actuation in, the state of each tick out.
//!
//! Each cycle advances the world by one `plant.dt` with the latest valid actuation. The first
//! cycle publishes the initial (trimmed) state without stepping. Safe state: while actuation is
//! missing, stale or invalid, the last valid one is held for `plant.hold_ms` of simulated time,
//! then the UAVs' own failsafe takes over (`plant.failsafe`: by default each autopilot holds
//! its position, [`OnboardHold`]). Fresh actuation ends the failsafe at once.

use crate::failsafe::OnboardHold;
use crate::setup::{export, hover_actuation, initial_state, params, schedule};
use crate::{Actuation as PlantActuation, DisturbanceSchedule, ExternalForces, Plant, StepError};
use acts_config::Failsafe;
use acts_kit::task::{Context, Fault, HoldCause, Inputs, Out, Task};
use acts_kit::{Cycle, Input};
use acts_shm_types::topology::{self, ProcessSpec};
use acts_shm_types::{Actuation, PlantState};
use nalgebra::Vector3;

#[derive(Debug, thiserror::Error)]
pub enum PlantTaskError {
    #[error(transparent)]
    Setup(#[from] crate::setup::SetupError),
    #[error("plant: {0}")]
    Build(#[from] crate::PlantError),
    #[error("plant step rejected: {0}")]
    Step(#[from] StepError),
    #[error("the simulation diverged at t = {time_s:.3} s")]
    Diverged { time_s: f64 },
    /// The start pose puts a part of the system into (or within the clearance mark of) an
    /// obstacle: the session would begin in a collision or with its mark already missed.
    #[error(
        "the start pose puts {part} {distance:.3} m from obstacles[{obstacle}] ({shape}), {limit}; move `initial` or the obstacle"
    )]
    StartInObstacle {
        part: crate::obstacles::Part,
        obstacle: usize,
        shape: &'static str,
        distance: f64,
        limit: String,
    },
}

pub struct PlantTask {
    plant: Plant,
    schedule: DisturbanceSchedule,
    /// The actuation applied: the latest valid one, or the fallback.
    cmd: PlantActuation,
    fallback: PlantActuation,
    /// The disturbance applied during the step that produced the published state.
    forces: ExternalForces,
    tick: u64,
    ticks: u64,
    /// Tick of the last valid actuation.
    last_cmd_tick: Option<u64>,
    hold_ticks: u64,
    /// Actuation older than this is stale (realtime): the plant holds, then its failsafe.
    stale_ns: u64,
    dt: f64,
    failsafe: Failsafe,
    /// The on-board hold's braking (m/s^2).
    hold_deceleration: f64,
    /// The autopilots' set-points while their hold is engaged.
    onboard: Option<OnboardHold>,
    /// `[goal]`, and how many ticks after first reaching it the session ends (goal.end_after_s).
    goal: acts_config::Goal,
    end_after_goal: Option<u64>,
    /// When the payload first reached the goal.
    reached_tick: Option<u64>,
}

impl PlantTask {
    fn advance(
        &mut self,
        c: &Cycle,
        out: &mut Out<PlantState>,
    ) -> Result<(), Fault<PlantTaskError>> {
        let mut result = Ok(());
        if c.index > 0 {
            self.forces = self.schedule.forces_at(self.plant.time());
            if let Err(e) = self.plant.step(&self.cmd, &self.forces) {
                result = Err(match e {
                    StepError::NonFiniteState => Fault::Fatal(PlantTaskError::Diverged {
                        time_s: self.plant.time(),
                    }),
                    e => Fault::Recoverable(e.into()),
                });
            }
            self.tick += 1;
        }
        self.publish(out);
        result
    }

    fn publish(&mut self, out: &mut Out<PlantState>) {
        let m = self.plant.m();
        let truth = *self.plant.state();
        let measured = self.plant.measure();
        let clearance = self.plant.clearance();
        let s = &mut out.sample;
        s.count = m as u32;
        s.time_s = self.tick as f64 * self.dt;
        export(&truth, &mut s.truth);
        export(&measured, &mut s.measured);
        s.collision = clearance.collision as u32;
        s.clearance_payload = clearance.payload.min(f64::MAX);
        s.disturbance_payload = self.forces.payload.into();
        for (o, c) in s.clearance_obstacle.iter_mut().zip(&clearance.per_obstacle) {
            *o = c.map(|d| d.min(f64::MAX));
        }
        for i in 0..m {
            s.clearance_cable[i] = clearance.cable[i].min(f64::MAX);
            s.clearance_uav[i] = clearance.uav[i].min(f64::MAX);
            s.disturbance_uav[i] = self.forces.uav[i].into();
        }
        out.tick = self.tick;
        out.end |= self.tick + 1 >= self.ticks;
        if let Some(after) = self.end_after_goal {
            if self.reached_tick.is_none()
                && self.goal.reached(
                    &out.sample.truth.payload_position,
                    &out.sample.truth.payload_orientation,
                )
            {
                self.reached_tick = Some(self.tick);
            }
            out.end |= self.reached_tick.is_some_and(|r| self.tick >= r + after);
        }
    }
}

impl Task for PlantTask {
    const SPEC: &'static ProcessSpec = &topology::PLANT;
    type Inputs = (Input<Actuation>,);
    type Output = PlantState;
    type Error = PlantTaskError;

    fn new(ctx: &Context) -> Result<Self, Self::Error> {
        let cfg = ctx.config;
        let pp = params(cfg);
        let init = initial_state(cfg, &pp)?;
        let plant = Plant::new(pp, &init)?;
        // Refuse a start inside an obstacle or within the clearance the marks ask for.
        let mark = cfg.marks.min_clearance_m.unwrap_or(0.0);
        if let Some(i) = plant.intrusion(mark.max(1e-9)) {
            return Err(PlantTaskError::StartInObstacle {
                part: i.part,
                obstacle: i.obstacle,
                shape: cfg.obstacles[i.obstacle].kind(),
                distance: i.distance,
                limit: if i.distance <= 0.0 || mark <= 0.0 {
                    "inside it".into()
                } else {
                    format!("closer than the clearance mark marks.min_clearance_m = {mark} m")
                },
            });
        }
        let schedule = schedule(cfg)?;
        let forces = schedule.forces_at(0.0);
        let fallback = hover_actuation(cfg);
        let dt = cfg.plant.dt;
        Ok(Self {
            plant,
            schedule,
            cmd: fallback,
            fallback,
            forces,
            tick: 0,
            ticks: ctx.ticks,
            last_cmd_tick: None,
            hold_ticks: (cfg.plant.hold_ms * 1e-3 / dt).round() as u64,
            stale_ns: (cfg.processes.plant.stale_ms * 1e6) as u64,
            dt,
            failsafe: cfg.plant.failsafe,
            hold_deceleration: cfg.plant.hold_deceleration,
            onboard: None,
            goal: cfg.goal.clone(),
            end_after_goal: cfg.goal.end_after_s.map(|e| (e / dt).round() as u64),
            reached_tick: None,
        })
    }

    fn stale_after_ns(&self, _: usize) -> u64 {
        self.stale_ns
    }

    fn step(
        &mut self,
        c: &Cycle,
        (actuation,): &Inputs<'_, Self>,
        out: &mut Out<PlantState>,
    ) -> Result<(), Fault<Self::Error>> {
        if let Some(a) = actuation.get() {
            for i in 0..self.plant.m() {
                self.cmd.uav[i].thrust = a.thrust[i];
                self.cmd.uav[i].torque = Vector3::from(a.torque[i]);
            }
            self.last_cmd_tick = Some(self.tick);
            self.onboard = None;
        }
        self.advance(c, out)
    }

    fn hold(
        &mut self,
        c: &Cycle,
        _: &Inputs<'_, Self>,
        out: &mut Out<PlantState>,
        _: HoldCause,
    ) -> Result<(), Fault<Self::Error>> {
        // Held briefly (an invalid sample between good ones), then the fallback.
        let expired = self
            .last_cmd_tick
            .is_none_or(|t| self.tick.saturating_sub(t) > self.hold_ticks);
        if c.index > 0 && expired {
            match self.failsafe {
                Failsafe::PositionHold => {
                    let s = *self.plant.state();
                    let a = self.hold_deceleration;
                    let hold = self
                        .onboard
                        .get_or_insert_with(|| OnboardHold::engage(&s, a));
                    hold.command(self.plant.params(), &s, &mut self.cmd);
                }
                Failsafe::HoverThrust => self.cmd = self.fallback,
            }
        }
        self.advance(c, out)
    }
}
