//! The cycle loop: `wait -> (process steps and publishes) -> finish`, in both clock modes.
//!
//! - [`Pacing::Timer`]: absolute-deadline timer (realtime haptic and plant). The release time
//!   of a cycle is its deadline on the period grid.
//! - [`Pacing::OnInput`]: the cycle starts when a new sample arrives on the trigger input
//!   (generator, controller; in lockstep also haptic and plant). Its release time is that
//!   sample's publish time, so lateness is the wake-up latency of the hop. With a fallback,
//!   a trigger silent for longer than its timeout hands the pacing to the fallback input until
//!   it speaks again (the controller keeps controlling on the plant state when references stop).
//!
//! Every cycle records wake-up lateness, compute time (wake to `finish`, wall and the thread's CPU time), the thread's CPU time from one
//! wake-up to the next (the step plus the loop's own waiting, waking and statistics), the age of the oldest
//! input at wake-up and deadline misses (release to `finish` beyond the deadline); a snapshot
//! goes to the monitor every `stats_interval` and a final one at [`CycleLoop::close`].
//!
//! With a heartbeat ([`CycleLoop::heartbeat`], realtime), every `finish` also writes a
//! [`Heartbeat`] (pid, cycles, end of the cycle) for the launcher's stall watch: one store into
//! a shared-memory blackboard entry, no event, no allocation.

use crate::KitError;
use crate::clock::{PeriodicTimer, now_ns, thread_cpu_ns};
use crate::ipc::{HeartbeatWriter, InputPort, Output};
use crate::shutdown::Shutdown;
use crate::stats::CycleRecorder;
use acts_shm_types::{
    CycleStats, FLAG_END, FLAG_STALE_INPUT, HEARTBEAT_LAST, Header, Heartbeat, InputStamp,
    MAX_INPUTS,
};
use std::time::Duration;

pub enum Pacing<'a> {
    /// Deadlines on the CLOCK_MONOTONIC grid `k * period_ns + phase_ns` (the same grid in
    /// every process, so timed loops keep their phase to each other).
    Timer {
        period_ns: u64,
        phase_ns: u64,
        spin_ns: u64,
    },
    /// `kick_first`: run the first cycle at once, without waiting (the plant publishes its
    /// initial state before any actuation exists).
    OnInput {
        trigger: &'a dyn InputPort,
        kick_first: bool,
        fallback: Option<Fallback<'a>>,
    },
}

/// The input that paces the cycles while the trigger is silent for more than `after_ns`.
#[derive(Clone, Copy)]
pub struct Fallback<'a> {
    pub input: &'a dyn InputPort,
    pub after_ns: u64,
}

#[derive(Debug, Clone, Copy)]
pub struct Cycle {
    pub index: u64,
    pub release_ns: u64,
    pub wake_ns: u64,
    /// The thread's CPU clock at wake ([`crate::clock::thread_cpu_ns`]) on the cycles that
    /// sample it (one in [`CPU_SAMPLE_EVERY`]).
    pub wake_cpu_ns: Option<u64>,
    /// Some input carries the end-of-session flag: run this cycle, then stop.
    pub end: bool,
}

impl Cycle {
    /// Cycle `tick` of a 1 kHz loop, released and woken on time: for tests and tools that
    /// drive a task by hand.
    pub fn at_tick(tick: u64) -> Self {
        Self {
            index: tick,
            release_ns: tick * 1_000_000,
            wake_ns: tick * 1_000_000,
            wake_cpu_ns: None,
            end: false,
        }
    }
}

pub enum Wake {
    Cycle(Cycle),
    Shutdown,
}

/// The thread's CPU clock is read on one cycle in this many, at wake and at finish, and at
/// the next cycle's wake (the whole cycle's CPU time). Each read is a system call (not in the
/// vDSO), ~2 us on a VM: read on every cycle, the four processes' reads cost a lockstep tick
/// more than the generator's step.
pub const CPU_SAMPLE_EVERY: u64 = 16;

/// A wait for the trigger this long without input counts as idle.
const IDLE: Duration = Duration::from_millis(50);

pub struct CycleLoop<'a> {
    pacing: Pacing<'a>,
    timer: Option<PeriodicTimer>,
    inputs: Vec<&'a dyn InputPort>,
    /// The first `aged` inputs make the input age (the ones a cycle needs).
    aged: usize,
    pub recorder: CycleRecorder,
    stats_out: Output<CycleStats>,
    shutdown: Shutdown,
    stats_interval_ns: u64,
    last_stats_ns: u64,
    last_trigger_seq: Option<u64>,
    /// When the trigger last delivered a new sample (CLOCK_MONOTONIC ns).
    last_trigger_ns: u64,
    last_fallback_seq: Option<u64>,
    kicked: bool,
    index: u64,
    /// The thread's CPU clock at the wake-up of the last sampled cycle (for the whole cycle's
    /// CPU time, read again at the next wake-up).
    last_wake_cpu_ns: Option<u64>,
    heartbeat: Option<HeartbeatWriter>,
    pid: u32,
    /// A heartbeat with [`HEARTBEAT_LAST`] went out.
    beat_last: bool,
    /// Lockstep on two CPUs: see [`CycleLoop::spin_hand_off`].
    spin: Option<SpinHandOff>,
    /// Lockstep: see [`CycleLoop::same_tick`].
    same_tick: usize,
}

/// Lockstep on two CPUs: how a chain process hands off without the kernel on the chain's path.
pub struct SpinHandOff {
    /// Woken before its sample (announced), the process spins this long for it, then sleeps.
    pub limit: Duration,
    /// The trigger of the process after next, which runs on this process's CPU: announced
    /// once this cycle's output is out, so that it spins there while the next process works.
    pub announce: crate::wake::Word,
}

/// How a cycle went, as the process saw it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Outcome {
    pub stale_input: bool,
    pub step_error: bool,
    /// The process's last cycle (its output carried the end of the session).
    pub last: bool,
}

impl Outcome {
    pub fn new(stale_input: bool, step_error: bool) -> Self {
        Self {
            stale_input,
            step_error,
            last: false,
        }
    }
}

impl<'a> CycleLoop<'a> {
    pub fn new(
        pacing: Pacing<'a>,
        inputs: Vec<&'a dyn InputPort>,
        recorder: CycleRecorder,
        stats_out: Output<CycleStats>,
        shutdown: Shutdown,
        stats_interval: Duration,
    ) -> Self {
        let timer = match &pacing {
            Pacing::Timer {
                period_ns,
                phase_ns,
                spin_ns,
            } => Some(PeriodicTimer::aligned(*period_ns, *phase_ns, *spin_ns)),
            Pacing::OnInput { .. } => None,
        };
        Self {
            pacing,
            timer,
            aged: inputs.len(),
            inputs,
            recorder,
            stats_out,
            shutdown,
            stats_interval_ns: stats_interval.as_nanos() as u64,
            last_stats_ns: now_ns(),
            last_trigger_seq: None,
            last_trigger_ns: now_ns(),
            last_fallback_seq: None,
            kicked: false,
            index: 0,
            last_wake_cpu_ns: None,
            heartbeat: None,
            pid: std::process::id(),
            beat_last: false,
            spin: None,
            same_tick: 0,
        }
    }

    /// Lockstep on two CPUs (the chain alternating between them): after each cycle, announce
    /// to the process after next; when woken before the trigger's sample, spin for it.
    pub fn spin_hand_off(mut self, spin: SpinHandOff) -> Self {
        self.spin = Some(spin);
        self
    }

    /// Lockstep: a cycle starts only once each of the first `n` inputs that has had a sample
    /// has its sample of the trigger's tick (or has lost its publisher). A publisher hands a
    /// sample to its readers one after another, and waits at a reader whose queue is full (a
    /// lagging monitor, lockstep's backpressure); the trigger's reader may hold the sample and
    /// wake meanwhile (its idle beat), while a later reader does not have it yet: the plant
    /// state of tick k reaches the haptic loop, which makes the command k, before it reaches
    /// the controller.
    pub fn same_tick(mut self, n: usize) -> Self {
        self.same_tick = n.min(self.inputs.len());
        self
    }

    /// Only the first `n` inputs count in the input age (the others are read on demand).
    pub fn aged(mut self, n: usize) -> Self {
        self.aged = n.min(self.inputs.len());
        self
    }

    /// Writes a [`Heartbeat`] to `out` after every cycle (the launcher's stall watch).
    pub fn heartbeat(mut self, out: HeartbeatWriter) -> Self {
        self.heartbeat = Some(out);
        self
    }

    fn beat(&mut self, at_ns: u64, last: bool) {
        let Some(out) = &self.heartbeat else {
            return;
        };
        out.beat(Heartbeat {
            pid: self.pid,
            flags: if last { HEARTBEAT_LAST } else { 0 },
            cycles: self.recorder.cycles,
            last_cycle_ns: at_ns,
        });
        self.beat_last |= last;
    }

    fn any_end(&self) -> bool {
        self.inputs
            .iter()
            .any(|i| i.arrival().is_some_and(|h| h.flags & FLAG_END != 0))
    }

    /// Waits for the next cycle. Input errors are returned; a shutdown request wins.
    pub fn wait(&mut self) -> Result<Wake, KitError> {
        self.wait_with(&mut || {})
    }

    /// [`CycleLoop::wait`], calling `idle` whenever a wait for the trigger times out (every
    /// 50 ms without input): the runner welcomes late joiners of its output there.
    pub fn wait_with(&mut self, idle: &mut dyn FnMut()) -> Result<Wake, KitError> {
        if self.shutdown.requested() {
            return Ok(Wake::Shutdown);
        }
        // Wake-up: when the timer returned or the trigger's sample was seen, before the other
        // inputs are taken (their cost is the cycle's, not the wake-up's lateness).
        let mut trigger_tick = None;
        let release_ns = match &self.pacing {
            Pacing::Timer { .. } => self.timer.as_mut().map(|t| t.wait()).unwrap_or_else(now_ns),
            Pacing::OnInput {
                trigger,
                kick_first,
                fallback,
            } => {
                if *kick_first && !self.kicked {
                    self.kicked = true;
                    now_ns()
                } else {
                    loop {
                        trigger.refresh()?;
                        // Any new sample starts a cycle, an invalid one too (the task holds).
                        if let Some(h) = trigger.arrival()
                            && Some(h.seq) != self.last_trigger_seq
                        {
                            self.last_trigger_seq = Some(h.seq);
                            self.last_trigger_ns = now_ns();
                            trigger_tick = Some(h.tick);
                            break h.publish_ns;
                        }
                        if self.shutdown.requested() {
                            return Ok(Wake::Shutdown);
                        }
                        let silent_ns = now_ns().saturating_sub(self.last_trigger_ns);
                        match fallback {
                            Some(f) if silent_ns > f.after_ns => {
                                f.input.refresh()?;
                                if let Some(h) = f.input.arrival()
                                    && Some(h.seq) != self.last_fallback_seq
                                {
                                    self.last_fallback_seq = Some(h.seq);
                                    break h.publish_ns;
                                }
                                // Either input may speak next.
                                f.input.wait_notified(Duration::from_millis(1))?;
                            }
                            Some(f) => {
                                // Keep the fallback's latest in view, so that taking over
                                // starts from a new sample, not from a backlog.
                                f.input.refresh()?;
                                self.last_fallback_seq = f.input.arrival().map(|h| h.seq);
                                let left = f.after_ns - silent_ns + 1;
                                trigger
                                    .wait_notified(Duration::from_nanos(left.min(50_000_000)))?;
                            }
                            None => {
                                let t0 = now_ns();
                                trigger.wait_notified(IDLE)?;
                                if let Some(s) = &self.spin
                                    && now_ns().saturating_sub(t0) < IDLE.as_nanos() as u64
                                {
                                    // Woken (by the announcement): the sample is on its way.
                                    trigger.spin(s.limit);
                                }
                                if now_ns().saturating_sub(t0) >= IDLE.as_nanos() as u64 {
                                    idle();
                                }
                            }
                        }
                    }
                }
            }
        };
        let wake_ns = now_ns();
        let wake_cpu_ns = match self.index % CPU_SAMPLE_EVERY {
            0 => {
                let cpu = thread_cpu_ns();
                self.last_wake_cpu_ns = Some(cpu);
                Some(cpu)
            }
            1 => {
                if let Some(prev) = self.last_wake_cpu_ns.take() {
                    self.recorder
                        .cycle_cpu
                        .record_ns(thread_cpu_ns().saturating_sub(prev));
                }
                None
            }
            _ => None,
        };
        // The trigger is drained already; refreshing it again takes nothing new.
        for i in &self.inputs {
            i.refresh()?;
        }
        if let Some(tick) = trigger_tick {
            for i in &self.inputs[..self.same_tick] {
                // One that never came is missing (the task holds); an older one's successor
                // is on its way.
                while i.has_publisher() && i.arrival().is_some_and(|h| h.tick < tick) {
                    if self.shutdown.requested() {
                        return Ok(Wake::Shutdown);
                    }
                    i.wait_notified(IDLE)?;
                    i.refresh()?;
                }
            }
        }
        let c = Cycle {
            index: self.index,
            release_ns,
            wake_ns,
            wake_cpu_ns,
            end: self.any_end(),
        };
        self.index += 1;
        Ok(Wake::Cycle(c))
    }

    /// Age of the oldest needed input sample at wake-up (None before any arrived).
    pub fn input_age_ns(&self, c: &Cycle) -> Option<u64> {
        self.inputs[..self.aged]
            .iter()
            .filter_map(|i| i.header())
            .map(|h| c.wake_ns.saturating_sub(h.publish_ns))
            .max()
    }

    /// Header for an output of this cycle: tick, the stamps of all inputs, the origin carried
    /// from `origin` (the operator command's stamp), the end flag and the stale flag.
    pub fn header(&self, c: &Cycle, tick: u64, origin: Option<&Header>, stale: bool) -> Header {
        let mut h = Header {
            tick,
            ..Default::default()
        };
        if let Some(o) = origin {
            h.origin_ns = o.origin_ns;
            h.origin_seq = o.origin_seq;
        }
        let mut n = 0;
        for i in self.inputs.iter().take(MAX_INPUTS) {
            h.inputs[n] = i.stamp().unwrap_or(InputStamp::default());
            n += 1;
        }
        h.input_count = n as u32;
        if c.end {
            h.flags |= FLAG_END;
        }
        if stale {
            h.flags |= FLAG_STALE_INPUT;
        }
        h
    }

    /// Closes a cycle: records its figures and publishes a snapshot when one is due.
    pub fn finish(&mut self, c: &Cycle, outcome: Outcome) {
        let done = now_ns();
        let cpu = c.wake_cpu_ns.map(|w| thread_cpu_ns().saturating_sub(w));
        let age = self.input_age_ns(c);
        self.recorder
            .record(c.release_ns, c.wake_ns, done, cpu, age);
        if outcome.stale_input {
            self.recorder.stale_cycles += 1;
        }
        if outcome.step_error {
            self.recorder.step_errors += 1;
        }
        self.beat(done, outcome.last);
        if done.saturating_sub(self.last_stats_ns) >= self.stats_interval_ns {
            self.last_stats_ns = done;
            self.publish_stats(false);
        }
        if let Some(s) = &self.spin {
            // After the hand-off, off the chain's path: the system call is this CPU's.
            s.announce.announce();
        }
    }

    fn publish_stats(&mut self, final_: bool) {
        let snap = self.recorder.snapshot(final_);
        let mut h = Header::default();
        if final_ {
            h.flags |= FLAG_END;
        }
        if let Err(e) = self.stats_out.publish(h, |s| *s = snap) {
            tracing::warn!("stats: {e}");
        }
    }

    /// Publishes the final statistics; call once before the process exits.
    pub fn close(mut self) -> CycleRecorder {
        if !self.beat_last {
            // Stopped without a last cycle (a shutdown, an error): no more heartbeats either.
            self.beat(now_ns(), true);
        }
        self.publish_stats(true);
        tracing::info!(
            cycles = self.recorder.cycles,
            misses = self.recorder.deadline_misses,
            stale = self.recorder.stale_cycles,
            "{} finished",
            self.recorder.name
        );
        self.recorder
    }
}
