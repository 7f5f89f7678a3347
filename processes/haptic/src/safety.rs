//! Safety around the device and the feedback, and the safe haptic cycle.
//!
//! - Driver data that is NaN/inf, outside the workspace (half extents grown by
//!   `workspace_margin`, m) or faster than `max_speed` (m/s), a failed read or a disconnected
//!   device: zero force and a zero command with device_ok = 0 (the generator then holds the
//!   payload), counted per reason.
//! - A device clock that stops: a sample whose timestamp has not advanced for more than
//!   `frozen_s` (counted in cycles of `dt`), or went backwards, is refused the same way. A real
//!   device's servo loop stamps every sample; a timestamp of 0 means "unknown" (the header's
//!   convention) and is not checked.
//! - A `read` that took longer than `read_budget_s` (wall time, when set) is a fault of that
//!   cycle; so is the first cycle after the [`crate::watchdog`] cut the force (the loop stalled).
//! - Recovery (reconnect or good data again) never jumps: the command ramps from zero over
//!   `resume_ramp_s` and the mapper's button history is reset. After a watchdog trip alone the
//!   device itself was fine (a late wake-up is the usual cause on a shared machine): the one
//!   refused cycle writes zero force, and the next one goes on at the command scale it had.
//!   A process restarted into a running session starts at full scale
//!   ([`SafetyMonitor::continue_session`]): the person still holds the device.
//! - Stale plant state (none for more than `stale_s`, or never any): the feedback force fades
//!   to zero over `fade_s`, and back up over the same time when fresh states return.
//!
//! [`HapticLoop`] runs one cycle: read -> check -> map (Eq. 46) -> feedback (Eq. 47, tank) ->
//! write, then a heartbeat for the watchdog when one runs ([`HapticLoop::start_watchdog`]). No
//! allocation per cycle. Times in s, forces in N (device frame).

use crate::driver::{DeviceInfo, DeviceState, DeviceStatus, DriverError, HapticDriver};
use crate::feedback::{FeedbackParams, ForceFeedback, MeasuredPayload, Rendered};
use crate::mapping::{CommandMapper, MappingParams};
use crate::param::{ParamError, non_negative, positive};
use crate::seen::SeenPayload;
use crate::watchdog::{WatchdogError, WatchdogParams, WatchdogStats, WatchdogThread};
use acts_shm_types::{HapticCommand, SystemState};
use nalgebra::Vector3;
use std::time::Instant;

/// Why a cycle's device data was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// NaN or inf in position or velocity.
    NonFinite,
    /// Position outside the workspace (plus margin).
    OutOfWorkspace,
    /// Speed above `max_speed`.
    Implausible,
    /// The device reports it is not connected (or the read said so).
    Disconnected,
    /// The read failed with another error.
    ReadError(DriverError),
    /// The device's timestamp has not advanced for more than `frozen_s`.
    Frozen,
    /// The device's timestamp went backwards.
    TimeReversed,
    /// The read took longer than `read_budget_s`.
    SlowRead,
    /// The watchdog cut the force since the last cycle: the loop had stalled.
    Watchdog,
}

/// Per-reason counters (cycles).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SafetyCounts {
    pub non_finite: u64,
    pub out_of_workspace: u64,
    pub implausible: u64,
    pub disconnected: u64,
    pub read_errors: u64,
    pub write_errors: u64,
    pub frozen: u64,
    pub time_reversed: u64,
    pub slow_reads: u64,
    /// Cycles refused because the watchdog had cut the force.
    pub watchdog: u64,
    /// Faulty -> good transitions.
    pub recoveries: u64,
    /// Cycles with a stale (or missing) plant state.
    pub stale_plant: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SafetyParams {
    /// Cycle period (s).
    pub dt: f64,
    /// Allowed excursion beyond the reported workspace (m): walls are not rigid.
    pub workspace_margin: f64,
    /// Highest plausible tip speed (m/s).
    pub max_speed: f64,
    /// Command ramp after a recovery and at a first start (s).
    pub resume_ramp_s: f64,
    /// A plant state older than this is stale (s) (config `haptic.stale_ms`).
    pub stale_s: f64,
    /// Feedback fade time (s).
    pub fade_s: f64,
    /// A device timestamp unchanged for longer than this is frozen (s, counted in cycles of
    /// `dt`; config `haptic.frozen_ms`).
    pub frozen_s: f64,
    /// Longest acceptable `read` (s of wall time; config `haptic.read_budget_ms`). None: not
    /// checked (lockstep, where wall time must not change the session).
    pub read_budget_s: Option<f64>,
}

impl Default for SafetyParams {
    /// 2 cm margin, 5 m/s (a hand flick is ~2 m/s), 0.5 s ramp, 20 ms stale, 0.2 s fade, 3 ms
    /// frozen, no read budget.
    fn default() -> Self {
        Self {
            dt: 1e-3,
            workspace_margin: 0.02,
            max_speed: 5.0,
            resume_ramp_s: 0.5,
            stale_s: 0.02,
            fade_s: 0.2,
            frozen_s: 0.003,
            read_budget_s: None,
        }
    }
}

impl SafetyParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("safety.dt", self.dt)?;
        non_negative("safety.workspace_margin", self.workspace_margin)?;
        positive("safety.max_speed", self.max_speed)?;
        non_negative("safety.resume_ramp_s", self.resume_ramp_s)?;
        positive("safety.stale_s", self.stale_s)?;
        non_negative("safety.fade_s", self.fade_s)?;
        positive("safety.frozen_s", self.frozen_s)?;
        if let Some(b) = self.read_budget_s {
            positive("safety.read_budget_s", b)?;
        }
        Ok(())
    }
}

/// What the loop saw of a cycle's read besides its result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReadContext {
    /// Wall time the read took (s).
    pub took_s: f64,
    /// The watchdog cut the force since the last cycle.
    pub watchdog_tripped: bool,
}

/// The monitor's decision on one device sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// The sample when it may be used.
    pub state: Option<DeviceState>,
    pub fault: Option<Fault>,
    /// Multiplies the command (0..1, ramps after a recovery).
    pub command_scale: f64,
}

/// Checks every device sample and the plant state's age. See the module doc.
#[derive(Debug, Clone)]
pub struct SafetyMonitor {
    p: SafetyParams,
    limit: Vector3<f64>,
    counts: SafetyCounts,
    /// Last sample was good.
    ok: bool,
    ramp: f64,
    fade: f64,
    last_fault: Option<Fault>,
    /// Repeats of one timestamp tolerated (`frozen_s` in cycles).
    frozen_cycles: u64,
    /// Last known device timestamp and how many samples since repeated it.
    last_stamp: Option<u64>,
    repeats: u64,
}

impl SafetyMonitor {
    pub fn new(p: SafetyParams, info: &DeviceInfo) -> Result<Self, ParamError> {
        p.validate()?;
        info.validate()?;
        Ok(Self {
            limit: info.workspace_half_extents.add_scalar(p.workspace_margin),
            counts: SafetyCounts::default(),
            ok: false,
            ramp: 0.0,
            fade: 0.0,
            last_fault: None,
            // The small epsilon keeps 3 ms / 1 ms at 3 cycles despite rounding.
            frozen_cycles: (p.frozen_s / p.dt + 1e-9).floor() as u64,
            last_stamp: None,
            repeats: 0,
            p,
        })
    }

    pub fn counts(&self) -> &SafetyCounts {
        &self.counts
    }

    /// The process was restarted into a running session, with the person still on the
    /// device: the command goes on at full scale from the first good sample. The generator
    /// held the person's last command meanwhile; a ramp from zero would brake the payload they
    /// push and accelerate it again. A device fault still ramps from zero.
    pub fn continue_session(&mut self) {
        self.ramp = 1.0;
    }

    pub fn params(&self) -> &SafetyParams {
        &self.p
    }

    pub fn last_fault(&self) -> Option<Fault> {
        self.last_fault
    }

    /// Current feedback gain (0..1).
    pub fn feedback_gain(&self) -> f64 {
        self.fade
    }

    /// Tracks the device clock on every sample read (faulty or not); Err when it is stuck or
    /// went back. A read error forgets it: a device may restart its clock on a reconnect.
    fn clock(&mut self, read: &Result<DeviceState, DriverError>) -> Result<(), Fault> {
        let stamp = match read {
            Ok(s) if s.timestamp_ns == 0 => return Ok(()), // unknown
            Ok(s) => s.timestamp_ns,
            Err(_) => {
                self.last_stamp = None;
                return Ok(());
            }
        };
        let prev = self.last_stamp.replace(stamp);
        match prev {
            Some(p) if stamp == p => {
                self.repeats += 1;
                if self.repeats > self.frozen_cycles {
                    return Err(Fault::Frozen);
                }
                Ok(())
            }
            Some(p) if stamp < p => {
                // Refused once; the new stamp is the reference from here on.
                self.repeats = 0;
                Err(Fault::TimeReversed)
            }
            _ => {
                self.repeats = 0;
                Ok(())
            }
        }
    }

    fn classify(
        &self,
        read: &Result<DeviceState, DriverError>,
        status: &DeviceStatus,
        ctx: &ReadContext,
        clock: Result<(), Fault>,
    ) -> Result<DeviceState, Fault> {
        let s = match read {
            Ok(s) => s,
            Err(DriverError::Disconnected) => return Err(Fault::Disconnected),
            Err(e) => return Err(Fault::ReadError(*e)),
        };
        if ctx.watchdog_tripped {
            return Err(Fault::Watchdog);
        }
        if self.p.read_budget_s.is_some_and(|b| ctx.took_s > b) {
            return Err(Fault::SlowRead);
        }
        if !status.connected {
            return Err(Fault::Disconnected);
        }
        clock?;
        if !s
            .position
            .iter()
            .chain(s.velocity.iter())
            .all(|x| x.is_finite())
        {
            return Err(Fault::NonFinite);
        }
        if (0..3).any(|i| s.position[i].abs() > self.limit[i]) {
            return Err(Fault::OutOfWorkspace);
        }
        if s.velocity.norm() > self.p.max_speed {
            return Err(Fault::Implausible);
        }
        Ok(*s)
    }

    /// Checks one device sample.
    pub fn check_device(
        &mut self,
        read: Result<DeviceState, DriverError>,
        status: &DeviceStatus,
        ctx: &ReadContext,
    ) -> Verdict {
        let clock = self.clock(&read);
        match self.classify(&read, status, ctx, clock) {
            Ok(s) => {
                if !self.ok && self.last_fault.is_some() {
                    self.counts.recoveries += 1;
                }
                self.ok = true;
                self.ramp = if self.p.resume_ramp_s > 0.0 {
                    (self.ramp + self.p.dt / self.p.resume_ramp_s).min(1.0)
                } else {
                    1.0
                };
                Verdict {
                    state: Some(s),
                    fault: None,
                    command_scale: self.ramp,
                }
            }
            Err(f) => {
                match f {
                    Fault::NonFinite => self.counts.non_finite += 1,
                    Fault::OutOfWorkspace => self.counts.out_of_workspace += 1,
                    Fault::Implausible => self.counts.implausible += 1,
                    Fault::Disconnected => self.counts.disconnected += 1,
                    Fault::ReadError(_) => self.counts.read_errors += 1,
                    Fault::Frozen => self.counts.frozen += 1,
                    Fault::TimeReversed => self.counts.time_reversed += 1,
                    Fault::SlowRead => self.counts.slow_reads += 1,
                    Fault::Watchdog => self.counts.watchdog += 1,
                }
                self.ok = false;
                // A stall of the loop, not of the device: no ramp from zero again.
                if f != Fault::Watchdog {
                    self.ramp = 0.0;
                }
                self.last_fault = Some(f);
                Verdict {
                    state: None,
                    fault: Some(f),
                    command_scale: 0.0,
                }
            }
        }
    }

    /// Advances the feedback fade with the age of the newest plant state (None: never any).
    /// Returns the gain (0..1) for the feedback force.
    pub fn plant_age(&mut self, age_s: Option<f64>) -> f64 {
        let fresh = age_s.is_some_and(|a| a.is_finite() && a <= self.p.stale_s);
        if !fresh {
            self.counts.stale_plant += 1;
        }
        let target = if fresh { 1.0 } else { 0.0 };
        let step = if self.p.fade_s > 0.0 {
            self.p.dt / self.p.fade_s
        } else {
            1.0
        };
        self.fade = if target > self.fade {
            (self.fade + step).min(target)
        } else {
            (self.fade - step).max(target)
        };
        self.fade
    }

    /// Counts a failed force write.
    pub fn write_failed(&mut self) {
        self.counts.write_errors += 1;
    }
}

/// The zero command sent while the device is faulty: payload held, device_ok = 0.
pub fn zero_command(mode: u32) -> HapticCommand {
    HapticCommand {
        mode,
        device_ok: 0,
        ..Default::default()
    }
}

/// Scales the operator's inputs (velocity, rates, elevation) by `s`.
fn scale_command(c: &mut HapticCommand, s: f64) {
    c.velocity.iter_mut().for_each(|x| *x *= s);
    c.rpy_rate.iter_mut().for_each(|x| *x *= s);
    c.elevation_rate *= s;
}

/// What one cycle produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleOutput {
    /// Command to publish (feedback_force filled with the rendered force).
    pub command: HapticCommand,
    /// Force written to the device (N, device frame).
    pub force: Vector3<f64>,
    pub fault: Option<Fault>,
    pub rendered: Option<Rendered>,
}

/// One safe haptic cycle around a driver.
pub struct HapticLoop<D: HapticDriver> {
    /// Declared first: stopped and joined before the driver is dropped.
    watchdog: Option<WatchdogThread>,
    driver: D,
    safety: SafetyMonitor,
    mapper: CommandMapper,
    feedback: ForceFeedback,
    /// The round trip the station measures (s), shown with the payload.
    round_trip_s: f64,
}

impl<D: HapticDriver> HapticLoop<D> {
    /// The driver must be open. Its info sets the workspace and caps the feedback's max force.
    pub fn new(
        driver: D,
        mapping: MappingParams,
        mut feedback: FeedbackParams,
        safety: SafetyParams,
    ) -> Result<Self, ParamError> {
        let info = driver.info();
        let safety = SafetyMonitor::new(safety, &info)?;
        feedback.max_force = feedback.max_force.min(info.max_force);
        feedback.axes = mapping.axes;
        Ok(Self {
            watchdog: None,
            driver,
            safety,
            mapper: CommandMapper::new(mapping)?,
            feedback: ForceFeedback::new(feedback)?,
            round_trip_s: 0.0,
        })
    }

    /// The round trip the station measures (s; shown to the device with the payload).
    pub fn set_round_trip(&mut self, s: f64) {
        if s.is_finite() && s >= 0.0 {
            self.round_trip_s = s;
        }
    }

    /// See [`SafetyMonitor::continue_session`].
    pub fn continue_session(&mut self) {
        self.safety.continue_session();
    }

    pub fn driver(&self) -> &D {
        &self.driver
    }
    pub fn driver_mut(&mut self) -> &mut D {
        &mut self.driver
    }
    pub fn safety(&self) -> &SafetyMonitor {
        &self.safety
    }
    pub fn mapper(&self) -> &CommandMapper {
        &self.mapper
    }
    pub fn feedback(&self) -> &ForceFeedback {
        &self.feedback
    }

    /// Starts the watchdog thread on the driver's force cutoff (see [`crate::watchdog`]); a
    /// running one is replaced. Ok(false): the driver has no cutoff, so a stall is counted and
    /// refused afterwards but the last force stays until the stuck call returns.
    pub fn start_watchdog(&mut self, p: WatchdogParams) -> Result<bool, WatchdogError> {
        self.stop_watchdog();
        let cutoff = self.driver.force_cutoff();
        let can_cut = cutoff.is_some();
        if !can_cut {
            tracing::warn!(
                "haptic device {:?} has no force cutoff: the watchdog cannot zero its force \
                 while a driver call is stuck",
                self.driver.info().name
            );
        }
        self.watchdog = Some(WatchdogThread::start(p, cutoff)?);
        Ok(can_cut)
    }

    /// Stops and joins the watchdog thread; its final stats. A cut it left is answered (zero
    /// written, then restored) so the device is not left cut.
    pub fn stop_watchdog(&mut self) -> Option<WatchdogStats> {
        let mut w = self.watchdog.take()?;
        w.stop();
        if w.tripped() && self.driver.write_force(&Vector3::zeros()).is_ok() {
            w.restore();
        }
        Some(w.stats())
    }

    /// Trips and longest gap of the running watchdog.
    pub fn watchdog(&self) -> Option<WatchdogStats> {
        self.watchdog.as_ref().map(WatchdogThread::stats)
    }

    /// One cycle with the newest plant state (the MEASURED part of `PlantState`, if any) and
    /// its age (s).
    pub fn cycle(&mut self, plant: Option<&SystemState>, plant_age_s: Option<f64>) -> CycleOutput {
        let out = self.run_cycle(plant, plant_age_s);
        if let Some(w) = &self.watchdog {
            w.beat();
        }
        out
    }

    fn run_cycle(&mut self, plant: Option<&SystemState>, plant_age_s: Option<f64>) -> CycleOutput {
        if let Some(s) = plant {
            let seen = SeenPayload {
                round_trip_s: self.round_trip_s,
                ..SeenPayload::from_system(s)
            };
            self.driver.show_payload(&seen);
        }
        let t0 = Instant::now();
        let read = self.driver.read();
        let took_s = t0.elapsed().as_secs_f64();
        let status = self.driver.status();
        // After the read: a stall inside it is seen by this cycle.
        let watchdog_tripped = self.watchdog.as_mut().is_some_and(WatchdogThread::tripped);
        let ctx = ReadContext {
            took_s,
            watchdog_tripped,
        };
        let was_ok = self.safety.ok;
        let v = self.safety.check_device(read, &status, &ctx);
        let gain = self.safety.plant_age(plant_age_s);
        let Some(state) = v.state else {
            let zeroed = self.driver.write_force(&Vector3::zeros()).is_ok();
            if !zeroed {
                self.safety.write_failed();
            }
            // Restored only once zero is written: the force from before the stall stays off.
            if zeroed && let Some(w) = self.watchdog.as_mut() {
                w.restore();
            }
            return CycleOutput {
                command: zero_command(self.mapper.mode().code()),
                force: Vector3::zeros(),
                fault: v.fault,
                rendered: None,
            };
        };
        if !was_ok {
            self.mapper.reset();
        }
        let mut command = self.mapper.map(&state);
        scale_command(&mut command, v.command_scale);
        let payload = plant.map(MeasuredPayload::from_system);
        // The force ramps with the command after a recovery too.
        let rendered = self.feedback.render(
            &command,
            payload.as_ref(),
            &state.velocity,
            gain * v.command_scale,
        );
        let force = if self.driver.write_force(&rendered.force).is_ok() {
            rendered.force
        } else {
            self.safety.write_failed();
            Vector3::zeros()
        };
        command.feedback_force = force.into();
        CycleOutput {
            command,
            force,
            fault: None,
            rendered: Some(rendered),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::OpenError;

    /// A driver that replays whatever the test puts in.
    struct Scripted {
        next: Result<DeviceState, DriverError>,
        connected: bool,
        written: Vector3<f64>,
    }

    impl HapticDriver for Scripted {
        fn open(&mut self) -> Result<(), OpenError> {
            Ok(())
        }
        fn close(&mut self) -> Result<(), DriverError> {
            Ok(())
        }
        fn read(&mut self) -> Result<DeviceState, DriverError> {
            self.next
        }
        fn write_force(&mut self, f: &Vector3<f64>) -> Result<(), DriverError> {
            self.written = *f;
            Ok(())
        }
        fn info(&self) -> DeviceInfo {
            DeviceInfo::phantom_omni_like("scripted")
        }
        fn status(&self) -> DeviceStatus {
            DeviceStatus {
                connected: self.connected,
                ..DeviceStatus::OK
            }
        }
    }

    fn at(x: f64) -> Result<DeviceState, DriverError> {
        Ok(DeviceState {
            position: Vector3::new(x, 0.0, 0.0),
            ..Default::default()
        })
    }

    fn looped() -> HapticLoop<Scripted> {
        let d = Scripted {
            next: at(0.053),
            connected: true,
            written: Vector3::zeros(),
        };
        HapticLoop::new(
            d,
            MappingParams::default(),
            FeedbackParams::default(),
            SafetyParams::default(),
        )
        .unwrap()
    }

    fn still() -> SystemState {
        SystemState {
            payload_orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn bad_data_gives_zero_force_and_command_with_a_reason() {
        let mut l = looped();
        let plant = still();
        for _ in 0..1000 {
            l.cycle(Some(&plant), Some(0.001));
        }
        // Pushing 0.05 m past the dead band: 0.5 m/s, the still payload pushes back 2 N.
        let out = l.cycle(Some(&plant), Some(0.001));
        assert!((out.command.velocity[0] - 0.5).abs() < 1e-12);
        assert!((out.force.x + 2.0).abs() < 1e-9, "{}", out.force);
        let cases = [
            (
                Ok(DeviceState {
                    position: Vector3::new(f64::NAN, 0.0, 0.0),
                    ..Default::default()
                }),
                Fault::NonFinite,
            ),
            (at(0.2), Fault::OutOfWorkspace),
            (
                Ok(DeviceState {
                    velocity: Vector3::new(0.0, 0.0, f64::INFINITY),
                    ..Default::default()
                }),
                Fault::NonFinite,
            ),
            (
                Ok(DeviceState {
                    velocity: Vector3::new(0.0, 9.0, 0.0),
                    ..Default::default()
                }),
                Fault::Implausible,
            ),
            (
                Err(DriverError::Device(-7)),
                Fault::ReadError(DriverError::Device(-7)),
            ),
        ];
        for (read, fault) in cases {
            l.driver_mut().next = read;
            let out = l.cycle(Some(&plant), Some(0.001));
            assert_eq!(out.fault, Some(fault));
            assert_eq!(out.command.velocity, [0.0; 3]);
            assert_eq!(out.command.device_ok, 0);
            assert_eq!(out.force, Vector3::zeros());
            assert_eq!(l.driver().written, Vector3::zeros());
        }
        let c = l.safety().counts();
        assert_eq!(
            (
                c.non_finite,
                c.out_of_workspace,
                c.implausible,
                c.read_errors
            ),
            (2, 1, 1, 1)
        );
    }

    #[test]
    fn reconnect_ramps_the_command_from_zero() {
        let mut l = looped();
        let plant = still();
        for _ in 0..600 {
            l.cycle(Some(&plant), Some(0.001));
        }
        l.driver_mut().connected = false;
        let out = l.cycle(Some(&plant), Some(0.001));
        assert_eq!(out.fault, Some(Fault::Disconnected));
        assert_eq!((out.command.velocity, out.command.device_ok), ([0.0; 3], 0));
        // Back, with the tip still displaced at 0.053 m (0.5 m/s): the command rises by
        // 0.5 m/s * 1 ms / 0.5 s = 1 mm/s per cycle, never jumps.
        l.driver_mut().connected = true;
        let mut prev = 0.0;
        for k in 1..=600 {
            let v = l.cycle(Some(&plant), Some(0.001)).command.velocity[0];
            assert!(
                v - prev <= 0.001 + 1e-12,
                "jump at cycle {k}: {prev} -> {v}"
            );
            if k == 250 {
                assert!((v - 0.25).abs() < 1e-9);
            }
            prev = v;
        }
        assert!((prev - 0.5).abs() < 1e-12);
        assert_eq!(l.safety().counts().recoveries, 1);
        assert_eq!(l.safety().counts().disconnected, 1);
    }

    #[test]
    fn stale_plant_fades_the_feedback() {
        let mut l = looped();
        let plant = still();
        for _ in 0..1000 {
            l.cycle(Some(&plant), Some(0.001));
        }
        assert!((l.cycle(Some(&plant), Some(0.001)).force.x + 2.0).abs() < 1e-9);
        // States stop: age grows past 20 ms; the force fades linearly over 0.2 s.
        let mut age = 0.001;
        let mut f = Vec::new();
        for _ in 0..300 {
            age += 0.001;
            f.push(l.cycle(Some(&plant), Some(age)).force.x);
        }
        // Fresh for ages <= 20 ms (18-19 cycles), then -2 N * (1 - n / 200) after n stale ones.
        assert!((f[17] + 2.0).abs() < 1e-9);
        assert!((f[19 + 99] + 1.0).abs() < 0.011, "{}", f[118]);
        assert!(f[19 + 200].abs() < 1e-12 && f[299] == 0.0);
        // The command itself is unaffected: the operator still steers.
        let out = l.cycle(Some(&plant), Some(1.0));
        assert!((out.command.velocity[0] - 0.5).abs() < 1e-12);
        assert_eq!(out.command.device_ok, 1);
        // No plant state at all: no feedback.
        let mut fresh = looped();
        for _ in 0..1000 {
            assert_eq!(fresh.cycle(None, None).force, Vector3::zeros());
        }
    }
}

#[cfg(test)]
mod device_checks {
    use super::*;

    fn monitor(p: SafetyParams) -> SafetyMonitor {
        SafetyMonitor::new(p, &DeviceInfo::phantom_omni_like("t")).unwrap()
    }

    fn stamped(ns: u64) -> Result<DeviceState, DriverError> {
        Ok(DeviceState {
            timestamp_ns: ns,
            ..Default::default()
        })
    }

    const MS: u64 = 1_000_000;
    const FAST: ReadContext = ReadContext {
        took_s: 1e-6,
        watchdog_tripped: false,
    };

    fn fault(m: &mut SafetyMonitor, read: Result<DeviceState, DriverError>) -> Option<Fault> {
        m.check_device(read, &DeviceStatus::OK, &FAST).fault
    }

    #[test]
    fn a_stamp_stuck_for_more_than_frozen_s_is_refused() {
        let mut m = monitor(SafetyParams::default());
        for k in 1..=100 {
            assert_eq!(fault(&mut m, stamped(k * MS)), None);
        }
        // 3 ms (3 repeats at 1 ms) is tolerated, the 4th repeat is frozen, and so on.
        for _ in 0..3 {
            assert_eq!(fault(&mut m, stamped(100 * MS)), None);
        }
        for _ in 0..5 {
            let v = m.check_device(stamped(100 * MS), &DeviceStatus::OK, &FAST);
            assert_eq!(
                (v.fault, v.state, v.command_scale),
                (Some(Fault::Frozen), None, 0.0)
            );
        }
        // Advancing again: good, and the command ramps from zero.
        let v = m.check_device(stamped(101 * MS), &DeviceStatus::OK, &FAST);
        assert_eq!(v.fault, None);
        assert!(v.command_scale > 0.0 && v.command_scale < 0.01);
        assert_eq!((m.counts().frozen, m.counts().recoveries), (5, 1));
        // A longer limit in cycles of dt: 10 ms tolerates 10 repeats.
        let mut m = monitor(SafetyParams {
            frozen_s: 0.01,
            ..Default::default()
        });
        let faults: Vec<_> = (0..12).map(|_| fault(&mut m, stamped(7))).collect();
        assert!(faults[..11].iter().all(Option::is_none), "{faults:?}");
        assert_eq!(faults[11], Some(Fault::Frozen));
    }

    #[test]
    fn a_restart_into_a_session_goes_on_at_full_scale_a_reconnect_ramps() {
        // First start: the command ramps from zero over resume_ramp_s (0.5 s at 1 kHz).
        let mut m = monitor(SafetyParams::default());
        let v = m.check_device(stamped(MS), &DeviceStatus::OK, &FAST);
        assert!(
            (v.command_scale - 0.002).abs() < 1e-12,
            "{}",
            v.command_scale
        );
        // Restarted into a running session: the person's push goes on at once.
        let mut m = monitor(SafetyParams::default());
        m.continue_session();
        let v = m.check_device(stamped(MS), &DeviceStatus::OK, &FAST);
        assert_eq!(v.command_scale, 1.0);
        // A device fault afterwards still ramps from zero.
        assert_eq!(
            fault(&mut m, Err(DriverError::Disconnected)),
            Some(Fault::Disconnected)
        );
        let v = m.check_device(stamped(2 * MS), &DeviceStatus::OK, &FAST);
        assert!(v.command_scale < 0.01, "{}", v.command_scale);
    }

    #[test]
    fn a_stamp_going_back_is_refused_once() {
        let mut m = monitor(SafetyParams::default());
        assert_eq!(fault(&mut m, stamped(50 * MS)), None);
        assert_eq!(fault(&mut m, stamped(49 * MS)), Some(Fault::TimeReversed));
        // The new stamp is the reference.
        assert_eq!(fault(&mut m, stamped(50 * MS)), None);
        assert_eq!(m.counts().time_reversed, 1);
        // A read error forgets the clock: a device may restart it on a reconnect.
        assert_eq!(
            fault(&mut m, Err(DriverError::Disconnected)),
            Some(Fault::Disconnected)
        );
        assert_eq!(fault(&mut m, stamped(MS)), None);
        // Every sample is tracked, refused or not: a bad sample still advances the clock.
        let nan = Ok(DeviceState {
            position: Vector3::new(f64::NAN, 0.0, 0.0),
            timestamp_ns: 5 * MS,
            ..Default::default()
        });
        assert_eq!(fault(&mut m, nan), Some(Fault::NonFinite));
        assert_eq!(fault(&mut m, stamped(4 * MS)), Some(Fault::TimeReversed));
    }

    #[test]
    fn an_unknown_stamp_is_not_checked() {
        let mut m = monitor(SafetyParams::default());
        for _ in 0..100 {
            assert_eq!(fault(&mut m, stamped(0)), None);
        }
        assert_eq!(m.counts().frozen, 0);
    }

    #[test]
    fn a_read_over_budget_or_after_a_watchdog_trip_is_refused() {
        let budget = SafetyParams {
            read_budget_s: Some(0.5e-3),
            ..Default::default()
        };
        let mut m = monitor(budget.clone());
        let ctx = |took_s, watchdog_tripped| ReadContext {
            took_s,
            watchdog_tripped,
        };
        let ok = &DeviceStatus::OK;
        assert_eq!(
            m.check_device(stamped(0), ok, &ctx(0.5e-3, false)).fault,
            None
        );
        let v = m.check_device(stamped(0), ok, &ctx(0.6e-3, false));
        assert_eq!((v.fault, v.state), (Some(Fault::SlowRead), None));
        let v = m.check_device(stamped(0), ok, &ctx(1e-6, true));
        assert_eq!((v.fault, v.state), (Some(Fault::Watchdog), None));
        // A failed read says more than its timing.
        let v = m.check_device(Err(DriverError::Device(-9)), ok, &ctx(1.0, true));
        assert_eq!(v.fault, Some(Fault::ReadError(DriverError::Device(-9))));
        let c = m.counts();
        assert_eq!((c.slow_reads, c.watchdog, c.read_errors), (1, 1, 1));
        // No budget (lockstep): a slow read is fine.
        let mut m = monitor(SafetyParams::default());
        assert_eq!(m.check_device(stamped(0), ok, &ctx(1.0, false)).fault, None);
    }

    #[test]
    fn new_params_are_checked() {
        let e = SafetyParams {
            frozen_s: 0.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "safety.frozen_s");
        let e = SafetyParams {
            read_budget_s: Some(f64::NAN),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "safety.read_budget_s");
        assert!(e.to_string().contains("safety.read_budget_s = NaN"), "{e}");
    }
}
