//! Device safety through the public API, with a stub driver: a frozen device clock, a read over
//! its budget, and the watchdog cutting the force while a read is stuck. Timing is only asserted
//! with wide margins (the machine is shared); the stalls themselves are sleeps of known length.

use acts_haptic::driver::{
    CutoffFlag, DeviceInfo, DeviceState, DeviceStatus, DriverError, ForceCutoff, HapticDriver,
    OpenError,
};
use acts_haptic::feedback::FeedbackParams;
use acts_haptic::mapping::MappingParams;
use acts_haptic::safety::{CycleOutput, Fault, HapticLoop, SafetyParams};
use acts_haptic::watchdog::WatchdogParams;
use acts_shm_types::SystemState;
use nalgebra::Vector3;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread;
use std::time::{Duration, Instant};

/// A cutoff that counts its calls.
#[derive(Default)]
struct Cutoff {
    flag: CutoffFlag,
    cuts: AtomicU64,
    restores: AtomicU64,
}

impl ForceCutoff for Cutoff {
    fn cut(&self) {
        self.cuts.fetch_add(1, Ordering::SeqCst);
        self.flag.cut();
    }
    fn restore(&self) {
        self.restores.fetch_add(1, Ordering::SeqCst);
        self.flag.restore();
    }
}

/// The tip held 0.053 m off centre (0.5 m/s commanded), stamped `tick` ns further per read.
struct Stub {
    stamp: u64,
    tick: u64,
    /// The next read sleeps this long.
    stall: Option<Duration>,
    cutoff: Option<Arc<Cutoff>>,
    /// Whether the force was cut when the stalled read returned.
    cut_when_stall_ended: Option<bool>,
    written: Vector3<f64>,
}

impl Stub {
    fn new(cutoff: Option<Arc<Cutoff>>) -> Self {
        Self {
            stamp: 0,
            tick: 1_000_000,
            stall: None,
            cutoff,
            cut_when_stall_ended: None,
            written: Vector3::zeros(),
        }
    }
}

impl HapticDriver for Stub {
    fn open(&mut self) -> Result<(), OpenError> {
        Ok(())
    }
    fn close(&mut self) -> Result<(), DriverError> {
        Ok(())
    }
    fn read(&mut self) -> Result<DeviceState, DriverError> {
        if let Some(d) = self.stall.take() {
            thread::sleep(d);
            self.cut_when_stall_ended = Some(self.cutoff.as_ref().is_some_and(|c| c.flag.is_cut()));
        }
        self.stamp += self.tick;
        Ok(DeviceState {
            position: Vector3::new(0.053, 0.0, 0.0),
            timestamp_ns: self.stamp,
            ..Default::default()
        })
    }
    fn write_force(&mut self, f: &Vector3<f64>) -> Result<(), DriverError> {
        self.written = *f;
        Ok(())
    }
    fn info(&self) -> DeviceInfo {
        DeviceInfo::phantom_omni_like("stub")
    }
    fn status(&self) -> DeviceStatus {
        DeviceStatus::OK
    }
    fn force_cutoff(&self) -> Option<Arc<dyn ForceCutoff>> {
        self.cutoff.clone().map(|c| c as Arc<dyn ForceCutoff>)
    }
}

fn looped(d: Stub, safety: SafetyParams) -> HapticLoop<Stub> {
    HapticLoop::new(
        d,
        MappingParams::default(),
        FeedbackParams::default(),
        safety,
    )
    .unwrap()
}

fn still() -> SystemState {
    SystemState {
        payload_orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    }
}

fn cycle(l: &mut HapticLoop<Stub>) -> CycleOutput {
    l.cycle(Some(&still()), Some(0.001))
}

/// Zero command with device_ok = 0 and zero force, written too.
fn assert_safe(l: &HapticLoop<Stub>, out: &CycleOutput, fault: Fault) {
    assert_eq!(out.fault, Some(fault));
    assert_eq!(out.command.velocity, [0.0; 3]);
    assert_eq!(out.command.device_ok, 0);
    assert_eq!(out.force, Vector3::zeros());
    assert_eq!(l.driver().written, Vector3::zeros());
}

/// The first good cycle after a fault: the command starts its ramp from zero.
fn assert_ramps_from_zero(out: &CycleOutput) {
    assert_eq!(out.fault, None);
    let v = out.command.velocity[0];
    assert!(v > 0.0 && v <= 0.5 * 0.002 + 1e-12, "{v}");
}

#[test]
fn a_frozen_device_clock_gives_zero_force_and_command() {
    let mut l = looped(Stub::new(None), SafetyParams::default());
    for _ in 0..1000 {
        cycle(&mut l);
    }
    // Ramped in: 0.5 m/s commanded, the still payload pushes back with 2 N.
    let out = cycle(&mut l);
    assert!((out.force.x + 2.0).abs() < 1e-9, "{}", out.force);
    l.driver_mut().tick = 0;
    // 3 ms without an advance are tolerated; from the 4th repeated stamp on it is frozen.
    for _ in 0..3 {
        assert_eq!(cycle(&mut l).fault, None);
    }
    for _ in 0..20 {
        let out = cycle(&mut l);
        assert_safe(&l, &out, Fault::Frozen);
    }
    l.driver_mut().tick = 1_000_000;
    assert_ramps_from_zero(&cycle(&mut l));
    let c = l.safety().counts();
    assert_eq!((c.frozen, c.recoveries), (20, 1));
}

#[test]
fn a_read_over_its_budget_is_a_fault_of_its_cycle() {
    // A 20 ms budget and a 30 ms read: the margin is the sleep, not the machine.
    let budget = SafetyParams {
        read_budget_s: Some(0.02),
        ..Default::default()
    };
    let mut l = looped(Stub::new(None), budget);
    for _ in 0..600 {
        cycle(&mut l);
    }
    l.driver_mut().stall = Some(Duration::from_millis(30));
    let out = cycle(&mut l);
    assert_safe(&l, &out, Fault::SlowRead);
    assert_ramps_from_zero(&cycle(&mut l));
    assert_eq!(l.safety().counts().slow_reads, 1);
}

#[test]
fn a_blocked_read_is_cut_before_it_returns_and_restored_after() {
    let cutoff = Arc::new(Cutoff::default());
    let mut l = looped(Stub::new(Some(cutoff.clone())), SafetyParams::default());
    assert!(l.start_watchdog(WatchdogParams::default()).unwrap());
    let mut before = 0.0;
    for _ in 0..10 {
        before = cycle(&mut l).command.velocity[0]; // the first beat arms it
    }
    // The read blocks 200 ms; the watchdog cuts 1.5-1.75 ms into it.
    l.driver_mut().stall = Some(Duration::from_millis(200));
    let t0 = Instant::now();
    let out = cycle(&mut l);
    assert!(t0.elapsed() >= Duration::from_millis(200));
    assert_eq!(l.driver().cut_when_stall_ended, Some(true));
    assert!(cutoff.cuts.load(Ordering::SeqCst) >= 1);
    // The cycle that resumed refused its sample, wrote zero and then restored.
    assert_safe(&l, &out, Fault::Watchdog);
    let stats = l.stop_watchdog().unwrap();
    assert!(!cutoff.flag.is_cut());
    assert!(cutoff.restores.load(Ordering::SeqCst) >= 1);
    assert!(stats.can_cut && stats.trips >= 1, "{stats:?}");
    assert!(stats.longest_gap_ns > 1_500_000, "{stats:?}");
    // The loop stalled, not the device (no read budget here): the command goes on at the
    // scale it had instead of ramping from zero again.
    let after = cycle(&mut l);
    assert_eq!(after.fault, None);
    assert!(
        after.command.velocity[0] > before,
        "{after:?} after {before}"
    );
    // The thread is gone: only this test holds the cutoff once the loop is dropped.
    drop(l);
    assert_eq!(Arc::strong_count(&cutoff), 1);
}

#[test]
fn a_loop_that_stops_cycling_is_cut_and_refuses_the_cycle_it_resumes_with() {
    let cutoff = Arc::new(Cutoff::default());
    let mut l = looped(Stub::new(Some(cutoff.clone())), SafetyParams::default());
    l.start_watchdog(WatchdogParams::default()).unwrap();
    cycle(&mut l);
    // Nobody calls the loop (the process is late, or stuck outside the driver).
    let t0 = Instant::now();
    while !cutoff.flag.is_cut() {
        assert!(t0.elapsed() < Duration::from_secs(10), "never cut");
        thread::sleep(Duration::from_millis(1));
    }
    let out = cycle(&mut l);
    assert_safe(&l, &out, Fault::Watchdog);
    assert_eq!(cutoff.restores.load(Ordering::SeqCst), 1);
    assert!(l.stop_watchdog().unwrap().trips >= 1);
    assert!(!cutoff.flag.is_cut());
    assert_eq!(l.safety().counts().watchdog, 1);
}

#[test]
fn without_a_cutoff_the_stall_is_still_counted_and_refused() {
    let mut l = looped(Stub::new(None), SafetyParams::default());
    assert!(!l.start_watchdog(WatchdogParams::default()).unwrap());
    cycle(&mut l);
    l.driver_mut().stall = Some(Duration::from_millis(50));
    let out = cycle(&mut l);
    assert_safe(&l, &out, Fault::Watchdog);
    let s = l.watchdog().unwrap();
    assert!(!s.can_cut && s.trips >= 1, "{s:?}");
}

#[test]
fn bad_watchdog_params_are_refused() {
    let mut l = looped(Stub::new(None), SafetyParams::default());
    let e = l
        .start_watchdog(WatchdogParams {
            limit_s: f64::NAN,
            ..Default::default()
        })
        .unwrap_err();
    assert!(e.to_string().contains("watchdog.limit_s"), "{e}");
    assert!(l.watchdog().is_none());
}
