//! The device watchdog: a thread that cuts the device's force when the haptic loop stalls,
//! without waiting for the stuck call (a `read` blocked in a USB transfer, say) to return.
//!
//! The loop stamps a heartbeat (monotonic ns) after every completed cycle. Every
//! `check_period_s` (0.25 ms) the thread compares it with the clock; once no cycle has completed
//! for more than `limit_s` (config `haptic.watchdog_ms`, 1.5 ms) it calls the driver's
//! [`ForceCutoff::cut`] once and counts a trip. The force is then zero within `limit_s +
//! check_period_s` (1.75 ms) of the last completed cycle, plus the thread's wake-up latency
//! (small under the realtime FIFO priority, which the thread inherits from the process).
//!
//! The loop's next cycle sees the trip: it refuses that cycle (`Fault::Watchdog`), writes zero
//! and only then restores the force, so the force written before the stall never comes back.
//! The cycle after renders a fresh force at the command scale of before: a trip alone (the
//! loop woke late, the device answered in budget) does not restart the recovery ramp, which
//! would slow the operator on every scheduling hiccup. A stuck read also misses its budget
//! and is refused with the ramp, as any device fault.
//!
//! It arms at the first heartbeat (opening the device and the ready barrier are no stall). It
//! cannot act when the whole process dies or is stopped; that is for the device's own watchdog.
//!
//! [`Watchdog`] is the decision, a pure function of the times; [`WatchdogThread`] runs it. The
//! checks neither allocate nor lock.

use crate::driver::ForceCutoff;
use crate::param::{ParamError, positive};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogParams {
    /// No completed cycle for longer than this cuts the force (s).
    pub limit_s: f64,
    /// Sleep between two checks (s).
    pub check_period_s: f64,
}

impl Default for WatchdogParams {
    /// 1.5 ms and 0.25 ms: the force is zero within 1.75 ms (< 2 ms) of the last cycle.
    fn default() -> Self {
        Self {
            limit_s: 1.5e-3,
            check_period_s: 0.25e-3,
        }
    }
}

impl WatchdogParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("watchdog.limit_s", self.limit_s)?;
        positive("watchdog.check_period_s", self.check_period_s)?;
        if self.check_period_s >= self.limit_s {
            return Err(ParamError::new(
                "watchdog.check_period_s",
                self.check_period_s,
                "must be shorter than watchdog.limit_s",
            ));
        }
        Ok(())
    }
}

/// What a check asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Not armed, progressing, or this stall was already cut.
    None,
    /// Stalled past the limit: cut the force.
    Cut,
}

/// The watchdog's decision on virtual times (ns); a heartbeat of 0 means no cycle yet.
#[derive(Debug, Clone)]
pub struct Watchdog {
    limit_ns: u64,
    /// The heartbeat the last cut was for: one cut per stall.
    cut_for_beat: Option<u64>,
    trips: u64,
    longest_gap_ns: u64,
}

impl Watchdog {
    pub fn new(limit_ns: u64) -> Self {
        Self {
            limit_ns,
            cut_for_beat: None,
            trips: 0,
            longest_gap_ns: 0,
        }
    }

    /// One check at `now_ns` of the last heartbeat `last_beat_ns`.
    pub fn check(&mut self, now_ns: u64, last_beat_ns: u64) -> Action {
        if last_beat_ns == 0 {
            return Action::None;
        }
        let gap = now_ns.saturating_sub(last_beat_ns);
        self.longest_gap_ns = self.longest_gap_ns.max(gap);
        if self.cut_for_beat == Some(last_beat_ns) {
            return Action::None;
        }
        if gap > self.limit_ns {
            self.cut_for_beat = Some(last_beat_ns);
            self.trips += 1;
            return Action::Cut;
        }
        Action::None
    }

    /// Cuts so far.
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// Longest time seen without a completed cycle (ns).
    pub fn longest_gap_ns(&self) -> u64 {
        self.longest_gap_ns
    }
}

/// What the watchdog has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WatchdogStats {
    pub trips: u64,
    /// Longest time without a completed cycle (ns), tripped or not.
    pub longest_gap_ns: u64,
    /// The driver gave a cutoff: a trip zeroes the force at once.
    pub can_cut: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum WatchdogError {
    #[error("haptic watchdog: {0}")]
    Param(#[from] ParamError),
    #[error("haptic watchdog: cannot start its thread: {0}")]
    Spawn(#[source] std::io::Error),
}

/// State shared by the loop and the thread.
#[derive(Debug)]
struct Shared {
    epoch: Instant,
    /// `now_ns` of the last completed cycle; 0: none yet.
    beat_ns: AtomicU64,
    /// Written by the thread after each cut (so a trip seen implies its cut happened).
    trips: AtomicU64,
    longest_gap_ns: AtomicU64,
    stop: AtomicBool,
}

impl Shared {
    /// Monotonic ns since `epoch`, from 1 (0 is "no beat").
    fn now_ns(&self) -> u64 {
        u64::try_from(self.epoch.elapsed().as_nanos())
            .unwrap_or(u64::MAX)
            .saturating_add(1)
    }
}

/// The running watchdog, owned by the loop. Dropping it stops and joins the thread.
pub struct WatchdogThread {
    shared: Arc<Shared>,
    cutoff: Option<Arc<dyn ForceCutoff>>,
    thread: Option<JoinHandle<()>>,
    seen_trips: u64,
    /// A trip not yet answered by a zero write and a restore.
    pending: bool,
}

impl WatchdogThread {
    /// Starts the thread; `cutoff` None still counts trips (and the loop still refuses the cycle
    /// after one) but cannot zero the force during the stall.
    pub fn start(
        p: WatchdogParams,
        cutoff: Option<Arc<dyn ForceCutoff>>,
    ) -> Result<Self, WatchdogError> {
        p.validate()?;
        let shared = Arc::new(Shared {
            epoch: Instant::now(),
            beat_ns: AtomicU64::new(0),
            trips: AtomicU64::new(0),
            longest_gap_ns: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let wd = Watchdog::new((p.limit_s * 1e9) as u64);
        let period = Duration::from_secs_f64(p.check_period_s);
        let (s, c) = (shared.clone(), cutoff.clone());
        let thread = thread::Builder::new()
            .name("haptic-watchdog".into())
            .spawn(move || run(&s, c.as_deref(), wd, period))
            .map_err(WatchdogError::Spawn)?;
        Ok(Self {
            shared,
            cutoff,
            thread: Some(thread),
            seen_trips: 0,
            pending: false,
        })
    }

    /// A cycle completed.
    pub fn beat(&self) {
        self.shared
            .beat_ns
            .store(self.shared.now_ns(), Ordering::Release);
    }

    /// A trip since the last call, or one not yet answered: the cycle must refuse its sample.
    pub fn tripped(&mut self) -> bool {
        let t = self.shared.trips.load(Ordering::Acquire);
        if t != self.seen_trips {
            self.seen_trips = t;
            self.pending = true;
        }
        self.pending
    }

    /// The loop wrote zero after a trip: the force may follow the writes again.
    pub fn restore(&mut self) {
        if self.pending {
            if let Some(c) = &self.cutoff {
                c.restore();
            }
            self.pending = false;
        }
    }

    pub fn stats(&self) -> WatchdogStats {
        WatchdogStats {
            trips: self.shared.trips.load(Ordering::Acquire),
            longest_gap_ns: self.shared.longest_gap_ns.load(Ordering::Relaxed),
            can_cut: self.cutoff.is_some(),
        }
    }

    /// Stops and joins the thread (idempotent).
    pub fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            // The thread has no panicking path; if it had one there is nothing left to undo.
            let _ = t.join();
        }
    }

    /// The thread has not ended (it only ends on `stop`).
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for WatchdogThread {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The thread: check, sleep, until told to stop. No allocation, no lock.
fn run(s: &Shared, cutoff: Option<&dyn ForceCutoff>, mut wd: Watchdog, period: Duration) {
    loop {
        thread::park_timeout(period);
        // Checked after the sleep too: a stop is no stall.
        if s.stop.load(Ordering::Acquire) {
            return;
        }
        let beat = s.beat_ns.load(Ordering::Acquire);
        if wd.check(s.now_ns(), beat) == Action::Cut {
            if let Some(c) = cutoff {
                c.cut();
            }
            s.trips.store(wd.trips(), Ordering::Release);
        }
        s.longest_gap_ns
            .store(wd.longest_gap_ns(), Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn cuts_once_per_stall_past_the_limit() {
        let mut w = Watchdog::new(3 * MS / 2);
        // Not armed before the first beat, however long.
        assert_eq!(w.check(50 * MS, 0), Action::None);
        // Beats every 1 ms, checked every 0.25 ms: never.
        for k in 1..=400u64 {
            let beat = (k / 4).max(1) * MS;
            assert_eq!(w.check(k * MS / 4, beat), Action::None, "check {k}");
        }
        assert_eq!(w.trips(), 0);
        assert_eq!(w.longest_gap_ns(), 3 * MS / 4);
        // The beat stops at 100 ms: exactly 1.5 ms later is still within the limit...
        let beat = 100 * MS;
        assert_eq!(w.check(beat + 3 * MS / 2, beat), Action::None);
        // ...just past it cuts, once, however long the stall lasts.
        assert_eq!(w.check(beat + 3 * MS / 2 + 1, beat), Action::Cut);
        for k in 1..1000 {
            assert_eq!(w.check(beat + 2 * MS + k * MS / 4, beat), Action::None);
        }
        assert_eq!(w.trips(), 1);
        let stalled = 2 * MS + 999 * MS / 4;
        assert_eq!(w.longest_gap_ns(), stalled);
        // The loop resumes: re-armed, a second stall cuts again.
        let beat = beat + 300 * MS;
        assert_eq!(w.check(beat + MS / 4, beat), Action::None);
        assert_eq!(w.check(beat + 2 * MS, beat), Action::Cut);
        assert_eq!(w.trips(), 2);
        assert_eq!(w.longest_gap_ns(), stalled);
    }

    #[test]
    fn a_beat_newer_than_the_clock_is_no_stall() {
        // The loop may stamp between the thread's two reads.
        let mut w = Watchdog::new(MS);
        assert_eq!(w.check(5 * MS, 5 * MS + 10), Action::None);
        assert_eq!(w.longest_gap_ns(), 0);
    }

    #[test]
    fn params_are_checked() {
        assert!(WatchdogParams::default().validate().is_ok());
        let e = WatchdogParams {
            limit_s: 0.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "watchdog.limit_s");
        let e = WatchdogParams {
            limit_s: 1e-3,
            check_period_s: 1e-3,
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "watchdog.check_period_s");
        assert!(
            e.to_string().contains("shorter than watchdog.limit_s"),
            "{e}"
        );
    }

    #[derive(Default)]
    struct Counted {
        cuts: AtomicU64,
        restores: AtomicU64,
    }

    impl ForceCutoff for Counted {
        fn cut(&self) {
            self.cuts.fetch_add(1, Ordering::SeqCst);
        }
        fn restore(&self) {
            self.restores.fetch_add(1, Ordering::SeqCst);
        }
    }

    /// Waits up to 10 s for `f` (wide: the machine is shared).
    fn eventually(f: impl Fn() -> bool) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if f() {
                return true;
            }
            thread::sleep(Duration::from_millis(1));
        }
        false
    }

    #[test]
    fn the_thread_cuts_a_stall_and_the_loop_restores() {
        let c = Arc::new(Counted::default());
        let mut w = WatchdogThread::start(WatchdogParams::default(), Some(c.clone())).unwrap();
        // Unarmed: no cut before the first beat.
        thread::sleep(Duration::from_millis(20));
        assert_eq!(c.cuts.load(Ordering::SeqCst), 0);
        assert!(!w.tripped());
        // One beat, then nothing: cut (once), seen by the loop, restored once.
        w.beat();
        assert!(eventually(|| c.cuts.load(Ordering::SeqCst) == 1));
        thread::sleep(Duration::from_millis(20));
        assert_eq!(c.cuts.load(Ordering::SeqCst), 1);
        assert!(w.tripped());
        assert!(w.tripped(), "pending until restored");
        w.restore();
        w.restore();
        assert!(!w.tripped());
        assert_eq!(c.restores.load(Ordering::SeqCst), 1);
        let s = w.stats();
        assert_eq!((s.trips, s.can_cut), (1, true));
        assert!(s.longest_gap_ns > 3 * MS / 2, "{s:?}");
        // Stopping joins the thread, which drops its handle on the cutoff.
        assert!(w.is_running());
        w.stop();
        assert!(!w.is_running());
        drop(w);
        assert_eq!(Arc::strong_count(&c), 1);
    }

    #[test]
    fn a_steady_loop_does_not_trip() {
        // Beats every ~1 ms against a 0.5 s limit (wide: the machine is shared).
        let c = Arc::new(Counted::default());
        let p = WatchdogParams {
            limit_s: 0.5,
            ..Default::default()
        };
        let mut w = WatchdogThread::start(p, Some(c.clone())).unwrap();
        for _ in 0..200 {
            w.beat();
            thread::sleep(Duration::from_millis(1));
        }
        w.stop();
        assert_eq!(c.cuts.load(Ordering::SeqCst), 0);
        assert!(!w.tripped());
        assert!(w.stats().longest_gap_ns < 500 * MS, "{:?}", w.stats());
    }

    #[test]
    fn without_a_cutoff_trips_are_still_counted() {
        let mut w = WatchdogThread::start(WatchdogParams::default(), None).unwrap();
        w.beat();
        assert!(eventually(|| w.stats().trips == 1));
        assert!(!w.stats().can_cut);
        assert!(w.tripped());
        w.restore();
        assert!(!w.tripped());
    }
}
