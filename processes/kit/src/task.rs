//! Tasks and the one runner that every control process uses.
//!
//! A process is a [`Task`]: a type built from the config, with typed inputs (a tuple of
//! [`Input`]s, in the order of its topology row) and one typed output. Each cycle the runner
//! hands it the latest sample of every input with its [`Status`], and calls
//! - [`Task::step`] when every input is fresh and valid: a short, pure computation of the output;
//! - [`Task::hold`] otherwise, or when `step` failed: what the process publishes while its inputs
//!   are stale, missing or invalid (its safe state).
//!
//! Everything else belongs to [`run_task`]: ports from the topology, the ready barrier, pacing in
//! both clock modes, stale detection and input validation, headers (tick, input stamps, chain
//! origin, end and stale flags), publishing, statistics, logging and shutdown.
//!
//! Staleness is judged on the wall clock in realtime only: in lockstep a cycle starts once every
//! needed input has its sample of the trigger's tick ([`CycleLoop::same_tick`]), so an input
//! there is fresh unless missing or invalid.

use crate::cycle::{Cycle, CycleLoop, Fallback, Outcome, Pacing, SpinHandOff, Wake};
use crate::ipc::{CONTROL_BUFFER, Input, InputPort, Session};
use crate::stats::CycleRecorder;
use crate::{Args, KitError, Mode, Process};
use acts_config::Config;
use acts_shm_types::topology::{self, Origin, ProcessSpec, ServiceSpec};
use acts_shm_types::{Header, Inject, Injection, Validate};
use iceoryx2::prelude::ZeroCopySend;
use std::cell::Ref;
use std::fmt::Debug;
use std::process::ExitCode;

/// A payload that crosses process boundaries.
pub trait Sample: Debug + Copy + Default + ZeroCopySend + Validate + Inject + 'static {}
impl<T: Debug + Copy + Default + ZeroCopySend + Validate + Inject + 'static> Sample for T {}

/// The config's `[[inject]]` entries for this process: its output is corrupted on purpose
/// while one is active (tests and fault campaigns). Session time is the tick's simulated time
/// in lockstep and the wall time since the process's first cycle in realtime.
struct Injector {
    /// This process's entries (the config decides when one is active).
    entries: Vec<acts_config::Inject>,
    /// Restarted: a `crash` entry does not fire again.
    rejoined: bool,
    seed: u64,
    first_wake_ns: Option<u64>,
    dt: f64,
    injected: u64,
}

impl Injector {
    fn new(cfg: &Config, name: &str, rejoined: bool) -> Option<Self> {
        let entries: Vec<_> = cfg
            .inject
            .iter()
            .filter(|j| j.process == name)
            .cloned()
            .collect();
        (!entries.is_empty()).then(|| Self {
            entries,
            rejoined,
            seed: cfg.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1,
            first_wake_ns: None,
            dt: cfg.plant.dt,
            injected: 0,
        })
    }

    /// Corrupts `sample` if an injection is active for this cycle.
    fn apply<S: Inject>(&mut self, c: &Cycle, tick: u64, mode: Mode, name: &str, sample: &mut S) {
        let t = match mode {
            Mode::Lockstep => tick as f64 * self.dt,
            Mode::Realtime => {
                let t0 = *self.first_wake_ns.get_or_insert(c.wake_ns);
                c.wake_ns.saturating_sub(t0) as f64 * 1e-9
            }
        };
        if let Some(j) = self.entries.iter().find(|j| j.active(name, t)) {
            let kind = match j.kind {
                acts_config::InjectKind::Nan => Injection::Nan,
                acts_config::InjectKind::Garbage => Injection::Garbage,
                acts_config::InjectKind::Crash => {
                    if !self.rejoined {
                        tracing::error!(tick, "{name}: crashing on purpose (config [[inject]])");
                        std::process::abort();
                    }
                    return;
                }
            };
            sample.inject(kind, &mut self.seed);
            self.injected += 1;
            if self.injected == 1 {
                tracing::warn!(
                    tick,
                    "{name}: injecting {kind:?} into our output (config [[inject]])"
                );
            }
        }
    }
}

/// How an input stood when the cycle started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// A valid sample within its stale limit.
    Fresh,
    /// The last valid sample is older than the task's limit (realtime only).
    Stale,
    /// No valid sample has arrived yet.
    Missing,
    /// The newest sample failed validation; the last valid one (if any) is still readable.
    Invalid,
}

/// The latest valid sample of one input, as the cycle sees it.
pub struct Latest<'a, T> {
    sample: Option<Ref<'a, T>>,
    pub header: Option<Header>,
    /// Wake-up time minus the sample's publish time.
    pub age_ns: Option<u64>,
    pub status: Status,
}

impl<'a, T> Latest<'a, T> {
    /// A fresh input outside a runner, for tests and tools that drive a task by hand.
    pub fn fresh_from(sample: Ref<'a, T>, header: Header) -> Self {
        Self {
            sample: Some(sample),
            header: Some(header),
            age_ns: Some(0),
            status: Status::Fresh,
        }
    }

    /// A fresh input of plant tick `tick`, stamped as a 1 kHz loop on time would, outside a
    /// runner.
    pub fn fresh_at(sample: Ref<'a, T>, tick: u64) -> Self {
        let header = Header {
            tick,
            publish_ns: tick * 1_000_000,
            ..Default::default()
        };
        Self::fresh_from(sample, header)
    }

    /// An input that has not arrived, outside a runner.
    pub fn missing() -> Self {
        Self {
            sample: None,
            header: None,
            age_ns: None,
            status: Status::Missing,
        }
    }
}

impl<T> Latest<'_, T> {
    /// The last valid sample, whatever its status (a hold may still use an old one).
    pub fn get(&self) -> Option<&T> {
        self.sample.as_deref()
    }

    /// The sample if it is fresh.
    pub fn fresh(&self) -> Option<&T> {
        (self.status == Status::Fresh).then(|| self.get()).flatten()
    }

    pub fn is_fresh(&self) -> bool {
        self.status == Status::Fresh
    }
}

/// What a task's inputs are: a tuple of [`Input`]s, opened from the topology row in order.
pub trait InputSet: Sized {
    /// The tuple of [`Latest`] views one cycle sees.
    type Latest<'a>
    where
        Self: 'a;

    fn open(session: &Session, specs: &[&'static ServiceSpec]) -> Result<Self, KitError>;
    fn ports(&self) -> Vec<&dyn InputPort>;
    /// `stale_ns[i]`: the stale limit of input `i` (ignored in lockstep).
    fn latest<'a>(&'a self, wake_ns: u64, stale_ns: &[u64], mode: Mode) -> Self::Latest<'a>;
    /// Whether each of the first `required` inputs is fresh (the later ones never hold).
    fn all_fresh(latest: &Self::Latest<'_>, required: usize) -> bool;
}

fn latest_of<'a, T: Sample>(
    input: &'a Input<T>,
    wake_ns: u64,
    stale_ns: u64,
    mode: Mode,
) -> Latest<'a, T> {
    let header = input.header();
    let age_ns = header.map(|h| wake_ns.saturating_sub(h.publish_ns));
    let status = if input.newest_invalid() {
        Status::Invalid
    } else {
        match age_ns {
            None => Status::Missing,
            Some(a) if mode == Mode::Realtime && a > stale_ns => Status::Stale,
            Some(_) => Status::Fresh,
        }
    };
    Latest {
        sample: input.borrow(),
        header,
        age_ns,
        status,
    }
}

fn open_input<T: Sample>(session: &Session, spec: &ServiceSpec) -> Result<Input<T>, KitError> {
    let want = acts_shm_types::type_name_of::<T>();
    if (spec.sample)() != want {
        return Err(KitError::Topology(format!(
            "input {} carries {}, but the task reads {want}",
            spec.name,
            (spec.sample)()
        )));
    }
    session.subscribe(spec.name, CONTROL_BUFFER)
}

macro_rules! input_set {
    ($n:literal; $($t:ident $i:tt),+) => {
        impl<$($t: Sample),+> InputSet for ($(Input<$t>,)+) {
            type Latest<'a> = ($(Latest<'a, $t>,)+);

            fn open(session: &Session, specs: &[&'static ServiceSpec]) -> Result<Self, KitError> {
                if specs.len() != $n {
                    return Err(KitError::Topology(format!(
                        "the topology lists {} inputs, the task reads {}",
                        specs.len(),
                        $n
                    )));
                }
                Ok(($(open_input::<$t>(session, specs[$i])?,)+))
            }

            fn ports(&self) -> Vec<&dyn InputPort> {
                vec![$(&self.$i as &dyn InputPort),+]
            }

            fn latest<'a>(&'a self, wake_ns: u64, stale_ns: &[u64], mode: Mode) -> Self::Latest<'a> {
                ($(latest_of(&self.$i, wake_ns, stale_ns[$i], mode),)+)
            }

            fn all_fresh(l: &Self::Latest<'_>, required: usize) -> bool {
                true $(&& ($i >= required || l.$i.is_fresh()))+
            }
        }
    };
}

input_set!(1; A 0);
input_set!(2; A 0, B 1);
input_set!(3; A 0, B 1, C 2);

/// The inputs one cycle of task `T` sees.
pub type Inputs<'a, T> = <<T as Task>::Inputs as InputSet>::Latest<'a>;

/// The output of a cycle. It persists across cycles: a hold that leaves it untouched publishes
/// the last value again.
#[derive(Debug, Default)]
pub struct Out<T> {
    pub sample: T,
    /// Plant tick of this output; preset to the newest tick among the inputs.
    pub tick: u64,
    /// Last sample of the session; preset from the inputs' end flag.
    pub end: bool,
    /// Publish this cycle's sample flagged [`acts_shm_types::FLAG_WITHHELD`]: it carries no
    /// command and its readers hold as if it were missing. Cleared before every cycle.
    pub withhold: bool,
}

/// Why [`Task::hold`] is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoldCause {
    /// An input is stale, missing or invalid (see each input's [`Status`]).
    Inputs,
    /// `step` returned a recoverable fault this cycle.
    StepFailed,
}

/// A failed step or hold.
#[derive(Debug)]
pub enum Fault<E> {
    /// The task holds and the process goes on.
    Recoverable(E),
    /// The process cannot go on (its world diverged): the runner ends it with this error.
    Fatal(E),
}

/// What a task is built from.
pub struct Context<'a> {
    pub config: &'a Config,
    pub mode: Mode,
    /// Plant ticks in the session (duration / dt).
    pub ticks: u64,
    /// The process was restarted into a running session (`--rejoin`): start from the latest
    /// samples, not from the config's initial state.
    pub rejoin: bool,
    /// Which side of a split session this process runs on (`All` on one machine).
    pub side: topology::Side,
}

/// One process of the session, in the spirit of copper-rs's `CuTask`.
pub trait Task: Sized {
    /// This process's row in the topology (inputs, output, pacing).
    const SPEC: &'static ProcessSpec;
    /// A tuple of [`Input`]s in the order of `SPEC.inputs`.
    type Inputs: InputSet;
    type Output: Sample;
    type Error: std::error::Error + Send + Sync + 'static;

    fn new(ctx: &Context) -> Result<Self, Self::Error>;

    /// Called once after the ready barrier, before the first cycle (set an initial output,
    /// start a clock).
    fn start(&mut self, _out: &mut Out<Self::Output>) -> Result<(), Self::Error> {
        Ok(())
    }

    /// The age beyond which input `input` is stale in realtime (default: never).
    fn stale_after_ns(&self, _input: usize) -> u64 {
        u64::MAX
    }

    /// Realtime: how long the trigger may be silent before the topology's fallback input paces
    /// the cycles (default: 2 ms).
    fn trigger_timeout_ns(&self) -> u64 {
        2_000_000
    }

    /// Every input fresh and valid: compute the output.
    fn step(
        &mut self,
        cycle: &Cycle,
        inputs: &Inputs<'_, Self>,
        out: &mut Out<Self::Output>,
    ) -> Result<(), Fault<Self::Error>>;

    /// Some input stale, missing or invalid, or `step` failed: publish the safe value.
    fn hold(
        &mut self,
        cycle: &Cycle,
        inputs: &Inputs<'_, Self>,
        out: &mut Out<Self::Output>,
        cause: HoldCause,
    ) -> Result<(), Fault<Self::Error>>;

    /// Called once after the last cycle (put a device in its safe state, close files).
    fn stop(&mut self) {}
}

/// A process's `main`: parses the common arguments, runs task `T`, maps errors to an exit code.
pub fn run_task<T: Task>() -> ExitCode {
    crate::main_with(T::SPEC.name, |args| run_task_with::<T>(args).map(drop))
}

/// Lockstep on two CPUs: how long an announced process spins for its sample before it sleeps
/// (longer than any step of the shipped scenes; a longer step costs a kernel wake-up only).
const SPIN_LIMIT: std::time::Duration = std::time::Duration::from_millis(1);

/// How long a restarted lockstep process waits for an input it does not require (its
/// publisher may never have sent one); ten of the welcome periods of a waiting publisher.
const REJOIN_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

/// Lockstep, restarted: waits until every input has its latest sample (each live publisher,
/// waiting on the stopped chain, hands it to a new reader: `Output::welcome_late_joiners`)
/// before the first cycle. Else that cycle would run on whichever came first: it would hold
/// for a missing state, or rejoin from less than it should, and the session's outcome would
/// depend on the order of the welcomes. A required input is waited for while it has a
/// publisher, one not required for up to [`REJOIN_GRACE`]; a shutdown ends the wait.
fn await_inputs_to_rejoin<O: Sample>(
    ports: &[&dyn InputPort],
    required: usize,
    output: &crate::ipc::Output<O>,
    shutdown: &crate::shutdown::Shutdown,
) -> Result<(), KitError> {
    let t0 = std::time::Instant::now();
    loop {
        let mut missing = None;
        for (i, port) in ports.iter().enumerate() {
            port.refresh()?;
            let waits = port.arrival().is_none()
                && port.has_publisher()
                && (i < required || t0.elapsed() < REJOIN_GRACE);
            if waits && missing.is_none() {
                missing = Some(*port);
            }
        }
        let Some(port) = missing else {
            return Ok(());
        };
        if shutdown.requested() {
            return Ok(());
        }
        // Our own readers may be restarted too.
        output.welcome_late_joiners()?;
        port.wait_notified(std::time::Duration::from_millis(10))?;
    }
}

/// Rate limit for repeated warnings: the first five, then every power of two.
fn worth_logging(n: u64) -> bool {
    n <= 5 || n.is_power_of_two()
}

/// Runs task `T` with `args` until the session ends or shutdown is requested; returns its
/// final statistics (also published to the monitor).
pub fn run_task_with<T: Task>(args: Args) -> Result<CycleRecorder, KitError> {
    let spec = T::SPEC;
    let timed = spec.realtime == topology::Pacing::Timer;
    let p = Process::start(spec.name, args, timed)?;
    let mode = p.args.mode;
    let ctx = Context {
        config: &p.config,
        mode,
        ticks: p.session_ticks().max(1),
        rejoin: p.args.rejoin,
        side: p.args.role.side(),
    };
    let mut task = T::new(&ctx).map_err(|e| KitError::task(spec.name, e))?;
    let out_spec = spec.output.ok_or_else(|| {
        KitError::Topology(format!("process {} has no output to publish", spec.name))
    })?;
    let writes = acts_shm_types::type_name_of::<T::Output>();
    if (out_spec.sample)() != writes {
        return Err(KitError::Topology(format!(
            "output {} carries {}, but the task writes {writes}",
            out_spec.name,
            (out_spec.sample)(),
        )));
    }
    let inputs = T::Inputs::open(&p.session, spec.inputs)?;
    let mut output = p
        .session
        .publish::<T::Output>(out_spec.name, p.args.role.side().readers(out_spec.readers))?;
    let stats = p.stats_output()?;
    let ports = inputs.ports();
    p.barrier(&[&output, &stats], &ports)?;

    let stale_ns: Vec<u64> = (0..ports.len()).map(|i| task.stale_after_ns(i)).collect();
    let pacing = match (mode, spec.realtime, spec.lockstep) {
        (Mode::Realtime, topology::Pacing::Timer, _) => p.timer_pacing(),
        (Mode::Realtime, topology::Pacing::OnInput(i), _) => Pacing::OnInput {
            trigger: ports[i],
            kick_first: spec.kick_first,
            fallback: spec.fallback.map(|f| Fallback {
                input: ports[f],
                after_ns: task.trigger_timeout_ns(),
            }),
        },
        // Lockstep: the chain answers every tick; a fallback would break the order.
        (Mode::Lockstep, _, topology::Pacing::OnInput(i)) => Pacing::OnInput {
            trigger: ports[i],
            kick_first: spec.kick_first,
            fallback: None,
        },
        (Mode::Lockstep, _, topology::Pacing::Timer) => {
            return Err(KitError::Topology(format!(
                "{}: lockstep needs an input to pace on",
                spec.name
            )));
        }
    };
    let mut lp: CycleLoop = p
        .cycle_loop(pacing, ports.clone(), stats)
        .aged(spec.required);
    match mode {
        // The launcher's stall watch reads it (realtime only: lockstep pauses with a stall).
        Mode::Realtime => lp = lp.heartbeat(p.heartbeat_output()?),
        // Every needed input of the tick, not an older one still in the queue behind it.
        Mode::Lockstep => lp = lp.same_tick(spec.required),
    }
    if let Some(announce) = p.spin_hand_off() {
        lp = lp.spin_hand_off(SpinHandOff {
            limit: SPIN_LIMIT,
            announce: p.session.wake_word(announce.name),
        });
    }
    if p.args.rejoin && mode == Mode::Lockstep {
        await_inputs_to_rejoin(&ports, spec.required, &output, &p.shutdown)?;
    }
    let mut out = Out::<T::Output>::default();
    task.start(&mut out)
        .map_err(|e| KitError::task(spec.name, e))?;
    let mut last_chain_seq = None;
    let mut faults = 0u64;
    let mut injector = Injector::new(&p.config, spec.name, p.args.rejoin);
    let result = loop {
        // Waiting long (lockstep: the chain stopped at a dead process): a restarted reader
        // gets our latest sample.
        let c = match lp.wait_with(&mut || {
            if let Err(e) = output.welcome_late_joiners() {
                tracing::warn!("{e}");
            }
        }) {
            Ok(Wake::Cycle(c)) => c,
            Ok(Wake::Shutdown) => break Ok(()),
            Err(e) => break Err(e),
        };
        let latest = inputs.latest(c.wake_ns, &stale_ns, mode);
        if let Some(i) = spec.chain_on
            && let Some(h) = ports[i].header()
            && h.origin_ns > 0
            && Some(h.origin_seq) != last_chain_seq
        {
            // The first sample that carries our command's stamp closes the chain.
            last_chain_seq = Some(h.origin_seq);
            lp.recorder
                .chain
                .record_ns(c.wake_ns.saturating_sub(h.origin_ns));
        }
        out.tick = ports
            .iter()
            .filter_map(|i| i.header().map(|h| h.tick))
            .max()
            .unwrap_or(0);
        out.end = c.end;
        out.withhold = false;
        let fresh = T::Inputs::all_fresh(&latest, spec.required);
        // A first cycle run before any input can exist (the plant's initial state) holds by
        // design: it is start-up, not a stale input.
        let start_up = spec.kick_first && c.index == 0;
        let held = !(fresh || start_up);
        let mut step_error = false;
        let r = if fresh {
            match task.step(&c, &latest, &mut out) {
                Err(Fault::Recoverable(e)) => {
                    step_error = true;
                    faults += 1;
                    if worth_logging(faults) {
                        tracing::warn!(
                            tick = out.tick,
                            count = faults,
                            "{} step: {e}; holding",
                            spec.name
                        );
                    }
                    task.hold(&c, &latest, &mut out, HoldCause::StepFailed)
                }
                r => r,
            }
        } else {
            task.hold(&c, &latest, &mut out, HoldCause::Inputs)
        };
        drop(latest);
        match r {
            Ok(()) => {}
            Err(Fault::Recoverable(e)) => {
                step_error = true;
                faults += 1;
                if worth_logging(faults) {
                    tracing::warn!(tick = out.tick, count = faults, "{} hold: {e}", spec.name);
                }
            }
            Err(Fault::Fatal(e)) => break Err(KitError::task(spec.name, e)),
        }
        let origin = match spec.origin {
            Origin::Starts => None,
            Origin::From(i) => ports[i].header(),
        };
        let mut h = lp.header(&c, out.tick, origin.as_ref(), held || step_error);
        if spec.origin == Origin::Starts {
            h.origin_ns = u64::MAX; // stamped at publish: this sample starts a chain
        }
        if out.end {
            h.flags |= acts_shm_types::FLAG_END;
        }
        if out.withhold {
            h.flags |= acts_shm_types::FLAG_WITHHELD;
        }
        let mut sample = out.sample;
        if let Some(inj) = injector.as_mut() {
            inj.apply(&c, out.tick, mode, spec.name, &mut sample);
        }
        if let Err(e) = output.publish(h, |s| *s = sample) {
            // Lockstep: a send waiting on a reader that died (its queue full) ends in an
            // error when the session's shutdown signal interrupts it; that is the shutdown.
            if mode == Mode::Lockstep
                && p.shutdown
                    .requested_within(std::time::Duration::from_millis(200))
            {
                tracing::info!("the last sample was cut short by the shutdown: {e}");
                break Ok(());
            }
            break Err(e);
        }
        lp.finish(
            &c,
            Outcome {
                last: out.end,
                ..Outcome::new(held, step_error)
            },
        );
        if out.end {
            break Ok(());
        }
    };
    task.stop();
    let stats = lp.close();
    result.map(|()| stats)
}
