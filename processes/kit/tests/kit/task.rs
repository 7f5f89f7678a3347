//! A small task of the test's own through `run_task_with`: inputs in, outputs out, and a
//! missing, invalid or stale input makes the runner call `hold` instead of `step`.

use acts_kit::task::{Context, Fault, HoldCause, Inputs, Out, Task, run_task_with};
use acts_kit::{Args, Cycle, Input, InputPort, Mode, Output, Session};
use acts_shm_types::topology::{Origin, Pacing, ProcessSpec, STATS_PREFIX, ServiceSpec};
use acts_shm_types::{
    CycleStats, FLAG_END, FLAG_STALE_INPUT, Header, Inject, Injection, Invalid, Reason, Validate,
};
use iceoryx2::prelude::ZeroCopySend;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
struct Num {
    v: f64,
}

impl Inject for Num {
    fn inject(&mut self, _: Injection, _: &mut u64) {
        self.v = f64::NAN;
    }
}

impl Validate for Num {
    fn validate(&self) -> Result<(), Invalid> {
        if self.v.is_finite() {
            Ok(())
        } else {
            Err(Invalid {
                field: "v",
                index: None,
                reason: Reason::NotFinite,
            })
        }
    }
}

static A: ServiceSpec = ServiceSpec::of::<Num>("test/a", "harness", &["sum"]);
static B: ServiceSpec = ServiceSpec::of::<Num>("test/b", "harness", &["sum"]);
/// Read on demand (`required` leaves it out): never published, it must not hold the task.
static C: ServiceSpec = ServiceSpec::of::<Num>("test/c", "harness", &["sum"]);
static SUM_OUT: ServiceSpec = ServiceSpec::of::<Num>("test/sum", "sum", &["harness"]);
static SUM: ProcessSpec = ProcessSpec {
    name: "sum",
    inputs: &[&A, &B, &C],
    required: 2,
    output: Some(&SUM_OUT),
    realtime: Pacing::OnInput(0),
    lockstep: Pacing::OnInput(0),
    kick_first: false,
    fallback: None,
    origin: Origin::From(0),
    chain_on: None,
};

/// The value `hold` publishes.
const HELD: f64 = -1.0;

/// out = 2 a + b when both are fresh; [`HELD`] otherwise.
struct Sum;

#[derive(Debug, thiserror::Error)]
#[error("never")]
struct Never;

impl Task for Sum {
    const SPEC: &'static ProcessSpec = &SUM;
    type Inputs = (Input<Num>, Input<Num>, Input<Num>);
    type Output = Num;
    type Error = Never;

    fn new(_: &Context) -> Result<Self, Never> {
        Ok(Sum)
    }

    fn stale_after_ns(&self, input: usize) -> u64 {
        if input == 1 { 100_000_000 } else { u64::MAX }
    }

    fn step(
        &mut self,
        _: &Cycle,
        (a, b, c): &Inputs<'_, Self>,
        out: &mut Out<Num>,
    ) -> Result<(), Fault<Never>> {
        assert!(c.get().is_none(), "test/c is never published");
        out.sample.v = 2.0 * a.get().map_or(0.0, |x| x.v) + b.get().map_or(0.0, |x| x.v);
        Ok(())
    }

    fn hold(
        &mut self,
        _: &Cycle,
        (a, b, _): &Inputs<'_, Self>,
        out: &mut Out<Num>,
        cause: HoldCause,
    ) -> Result<(), Fault<Never>> {
        assert_eq!(cause, HoldCause::Inputs);
        assert!(a.is_fresh() && !b.is_fresh());
        out.sample.v = HELD;
        Ok(())
    }
}

fn args(session: &str, mode: Mode) -> Args {
    Args {
        config: PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/hover.toml"
        )),
        session: session.into(),
        mode,
        duration: None,
        out: None,
        rejoin: false,
        role: acts_kit::cli::Role::All,
        cpu: Vec::new(),
    }
}

struct Harness {
    _session: Session,
    a: Output<Num>,
    b: Output<Num>,
    _c: Output<Num>,
    sum: Input<Num>,
    _stats: Input<CycleStats>,
    seen: Option<u64>,
}

impl Harness {
    /// Opens the harness's ports and waits for the task; if that fails, says why the task
    /// did not come (its runner's result).
    fn open_with(
        session: &str,
        mode: Mode,
        runner: &mut Option<
            std::thread::JoinHandle<Result<acts_kit::stats::CycleRecorder, acts_kit::KitError>>,
        >,
    ) -> Self {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| Self::open(session, mode))) {
            Ok(h) => h,
            Err(e) => {
                let why = runner.take().map(|r| r.join().map(|r| r.map(drop)));
                let e = e
                    .downcast_ref::<String>()
                    .cloned()
                    .unwrap_or_else(|| "(no message)".into());
                panic!("harness: {e}; the task's runner: {why:?}");
            }
        }
    }

    fn open(session: &str, mode: Mode) -> Self {
        let s = Session::open(session, "harness", mode).unwrap();
        let a = s.publish::<Num>(A.name, 1).unwrap();
        let b = s.publish::<Num>(B.name, 1).unwrap();
        let c = s.publish::<Num>(C.name, 1).unwrap();
        let sum = s.subscribe::<Num>(SUM_OUT.name, 16).unwrap();
        let stats = s
            .subscribe::<CycleStats>(&format!("{STATS_PREFIX}sum"), 16)
            .unwrap();
        let shutdown = acts_kit::shutdown::Shutdown::manual();
        acts_kit::ipc::ready_barrier(
            &[&a, &b, &c],
            &[&sum, &stats],
            Duration::from_secs(20),
            &shutdown,
        )
        .unwrap();
        Self {
            _session: s,
            a,
            b,
            _c: c,
            sum,
            _stats: stats,
            seen: None,
        }
    }

    fn send(out: &mut Output<Num>, v: f64, flags: u32) {
        let h = Header {
            flags,
            ..Default::default()
        };
        out.publish(h, |s| s.v = v).unwrap();
    }

    /// Publishes b (when given) then a, the trigger; returns the task's answer and its flags.
    fn cycle(&mut self, a: f64, b: Option<f64>, flags: u32) -> (f64, u32) {
        if let Some(b) = b {
            Self::send(&mut self.b, b, 0);
        }
        Self::send(&mut self.a, a, flags);
        self.answer()
    }

    /// Waits for the task's next answer; its value and flags.
    fn answer(&mut self) -> (f64, u32) {
        let t0 = Instant::now();
        loop {
            self.sum.refresh().unwrap();
            if let Some(h) = self.sum.arrival()
                && Some(h.seq) != self.seen
            {
                self.seen = Some(h.seq);
                return (self.sum.with(|s, _| s.v).unwrap(), h.flags);
            }
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "no answer from the task"
            );
            self.sum.wait_notified(Duration::from_millis(50)).unwrap();
        }
    }
}

fn session_id(name: &str) -> String {
    format!("kit-task-{name}-{}", std::process::id())
}

#[test]
fn lockstep_steps_on_fresh_inputs_and_holds_on_missing_or_invalid_ones() {
    let id = session_id("lockstep");
    let runner = {
        let id = id.clone();
        std::thread::spawn(move || run_task_with::<Sum>(args(&id, Mode::Lockstep)))
    };
    let mut runner = Some(runner);
    let mut h = Harness::open_with(&id, Mode::Lockstep, &mut runner);

    // b never arrived: missing, so hold.
    let (v, flags) = h.cycle(2.0, None, 0);
    assert_eq!(v, HELD);
    assert_ne!(flags & FLAG_STALE_INPUT, 0);
    // Both fresh: step.
    let (v, flags) = h.cycle(2.0, Some(1.0), 0);
    assert_eq!(v, 5.0);
    assert_eq!(flags & FLAG_STALE_INPUT, 0);
    // An invalid b is refused, not latched: hold, although an older valid b exists.
    assert_eq!(h.cycle(3.0, Some(f64::NAN), 0).0, HELD);
    // A valid b again: step with it, not with the NaN.
    assert_eq!(h.cycle(4.0, Some(2.0), 0).0, 10.0);
    // The end flag travels through and ends the task.
    let (v, flags) = h.cycle(1.0, Some(0.5), FLAG_END);
    assert_eq!(v, 2.5);
    assert_ne!(flags & FLAG_END, 0);

    let s = runner.take().unwrap().join().unwrap().unwrap();
    drop(h);
    acts_kit::ipc::remove_session_entries(&id);
    assert_eq!(s.cycles, 5);
    assert_eq!(s.stale_cycles, 2);
    assert_eq!(s.step_errors, 0);
}

#[test]
fn a_restarted_lockstep_task_waits_for_every_input_before_its_first_cycle() {
    let id = session_id("rejoin");
    let runner = {
        let id = id.clone();
        let mut a = args(&id, Mode::Lockstep);
        a.rejoin = true;
        std::thread::spawn(move || run_task_with::<Sum>(a))
    };
    let mut runner = Some(runner);
    let mut h = Harness::open_with(&id, Mode::Lockstep, &mut runner);
    // The trigger comes first and b only later (as a stopped chain's publishers hand their
    // latest to a restarted reader, in any order): the first cycle steps on both, it does
    // not hold for b. c has a publisher that never sends: it holds the start up only for
    // the grace period.
    Harness::send(&mut h.a, 2.0, 0);
    std::thread::sleep(Duration::from_millis(100));
    Harness::send(&mut h.b, 1.0, 0);
    let (v, flags) = h.answer();
    assert_eq!(v, 5.0, "the first cycle held");
    assert_eq!(flags & FLAG_STALE_INPUT, 0);
    let (v, _) = h.cycle(1.0, Some(0.5), FLAG_END);
    assert_eq!(v, 2.5);
    let s = runner.take().unwrap().join().unwrap().unwrap();
    drop(h);
    acts_kit::ipc::remove_session_entries(&id);
    assert_eq!((s.cycles, s.stale_cycles), (2, 0));
}

#[test]
fn realtime_holds_while_an_input_is_older_than_its_limit() {
    let id = session_id("realtime");
    let runner = {
        let id = id.clone();
        std::thread::spawn(move || run_task_with::<Sum>(args(&id, Mode::Realtime)))
    };
    let mut runner = Some(runner);
    let mut h = Harness::open_with(&id, Mode::Realtime, &mut runner);

    // b is published just before a: far inside its 100 ms limit.
    assert_eq!(h.cycle(1.0, Some(1.0), 0).0, 3.0);
    // Ten times the limit later, b is stale.
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(h.cycle(1.0, None, 0).0, HELD);
    // Fresh again: back to step, no restart needed.
    assert_eq!(h.cycle(1.0, Some(2.0), FLAG_END).0, 4.0);
    runner.take().unwrap().join().unwrap().unwrap();
    drop(h);
    acts_kit::ipc::remove_session_entries(&id);
}

#[test]
fn a_lockstep_cycle_waits_for_each_needed_input_of_its_triggers_tick() {
    let id = session_id("same-tick");
    let runner = {
        let id = id.clone();
        std::thread::spawn(move || run_task_with::<Sum>(args(&id, Mode::Lockstep)))
    };
    let mut runner = Some(runner);
    let mut h = Harness::open_with(&id, Mode::Lockstep, &mut runner);
    let at = |tick| Header {
        tick,
        ..Default::default()
    };
    h.b.publish(at(4), |s| s.v = 1.0).unwrap();
    assert_eq!(h.cycle(2.0, None, 0).0, 5.0);
    // b of tick 5 comes 100 ms after the trigger of tick 5 (a publisher still handing its
    // sample to the readers before ours): the cycle steps on it, not on b of tick 4.
    h.a.publish(at(5), |s| s.v = 3.0).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    h.b.publish(at(5), |s| s.v = 10.0).unwrap();
    let (v, _) = h.answer();
    assert_eq!(v, 16.0, "the cycle used b of tick 4");
    let (v, _) = h.cycle(1.0, Some(0.5), FLAG_END);
    assert_eq!(v, 2.5);
    let s = runner.take().unwrap().join().unwrap().unwrap();
    drop(h);
    acts_kit::ipc::remove_session_entries(&id);
    assert_eq!((s.cycles, s.stale_cycles), (3, 0));
}
