//! iceoryx2 ports under a per-session prefix.
//!
//! Every service is a publish-subscribe service with [`Header`] as user header plus a wake word
//! of the same name ([`crate::wake`]): the publisher wakes it after each send so that
//! input-driven processes sleep in the kernel instead of polling. QoS depends on the clock mode:
//! - lockstep: no safe overflow and `RetryUntilDelivered`: a slow monitor slows the session
//!   down instead of losing samples, which keeps recordings and outcomes deterministic;
//! - realtime: safe overflow: a slow reader loses its oldest samples, a writer never blocks.
//!
//! Isolation: the iceoryx2 global prefix is `acts_<session>_`, so every /dev/shm and
//! /tmp/iceoryx2 entry of a session carries the session id and two sessions never meet.
//!
//! Validation: every received sample is checked ([`Validate`]); one that fails is counted and
//! never latched, so a consumer keeps the last valid sample and sees the input as invalid.
//! A wait interrupted by a signal (SIGSTOP/SIGCONT, EINTR) is a wake-up, not an error.
//!
//! Waking: a reader arms its wake word when it looks at its subscriber ([`InputPort::refresh`])
//! and sleeps on the armed value ([`InputPort::wait_notified`]): a sample sent in between
//! changed the word, so the sleep returns at once.

use crate::clock::now_ns;
use crate::{KitError, Mode};
use acts_shm_types::{Header, InputStamp, Validate};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use std::cell::{Cell, Ref, RefCell};
use std::fmt::Debug;
use std::time::Duration;

/// Largest buffer a subscriber may ask for (the monitor's).
const MAX_BUFFER: usize = 1024;
/// Buffer of a control process's subscriber: it only ever needs the latest sample.
pub const CONTROL_BUFFER: usize = 4;

/// The iceoryx2 prefix of a session.
pub fn session_prefix(session: &str) -> String {
    format!("acts_{session}_")
}

/// Where iceoryx2 0.10 keeps what a session creates: shared memory under /dev/shm, and the
/// service and node records (and the event sockets) under /tmp/iceoryx2.
pub const ICEORYX2_DIRS: [&str; 2] = ["/dev/shm", "/tmp/iceoryx2"];

/// Every entry of `session` under [`ICEORYX2_DIRS`] (any depth), e.g. to list leftovers.
pub fn session_entries(session: &str) -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, prefix: &str, found: &mut Vec<std::path::PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                found.push(e.path());
            } else if e.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&e.path(), prefix, found);
            }
        }
    }
    let prefix = session_prefix(session);
    let mut found = Vec::new();
    for d in ICEORYX2_DIRS {
        walk(std::path::Path::new(d), &prefix, &mut found);
    }
    found
}

/// Removes every entry of `session` (before and after a session: iceoryx2 keeps a management
/// segment per prefix that no node owns, and a process killed outright leaves its own);
/// returns how many were removed. Only while no process of the session runs.
pub fn remove_session_entries(session: &str) -> usize {
    session_entries(session)
        .into_iter()
        .filter(|p| {
            if p.is_dir() {
                std::fs::remove_dir_all(p).is_ok()
            } else {
                std::fs::remove_file(p).is_ok()
            }
        })
        .count()
}

/// iceoryx2's config for `session`: its prefix.
fn session_config(session: &str) -> Result<Config, KitError> {
    let mut config = Config::default();
    config.global.prefix = FileName::new(session_prefix(session).as_bytes())
        .map_err(|e| KitError::ipc(format!("session prefix for {session:?}"), e))?;
    Ok(config)
}

/// How many nodes of `session` are alive (their process runs), if they can be listed.
fn live_nodes(session: &str) -> Option<usize> {
    let config = session_config(session).ok()?;
    let mut alive = 0;
    Node::<ipc::Service>::list(&config, |state| {
        if matches!(state, NodeState::Alive(_)) {
            alive += 1;
        }
        CallbackProgression::Continue
    })
    .ok()?;
    Some(alive)
}

/// For a process whose launcher died (its parent changed; the launcher's SIGTERM stopped
/// it): the launcher cannot remove the session's entries, so the session's last process does,
/// once its own node is gone and no node of the session is alive. The others leave them to it.
pub fn sweep_orphaned_session(session: &str) {
    if validate_session(session).is_err() || live_nodes(session) != Some(0) {
        return;
    }
    let removed = remove_session_entries(session);
    tracing::info!(
        entries = removed,
        "the launcher is gone and no process of the session is left: removed the session's entries"
    );
}

/// Checks a session id: it becomes part of file names.
pub fn validate_session(session: &str) -> Result<(), KitError> {
    if session.is_empty()
        || session.len() > 64
        || !session
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
    {
        return Err(KitError::Session(session.to_string()));
    }
    Ok(())
}

pub struct Session {
    pub node: Node<ipc::Service>,
    pub mode: Mode,
    pub name: String,
    /// The session's wake words ([`crate::wake`]).
    wake: std::sync::Arc<crate::wake::WakePage>,
}

impl Session {
    /// The wake word of `service` ([`crate::wake`]): for a lockstep process that announces the
    /// sample its successor is making to that sample's reader.
    pub fn wake_word(&self, service: &str) -> crate::wake::Word {
        self.wake.word(service)
    }

    /// Creates this process's node with iceoryx2's signal handling disabled (ctrlc owns the
    /// signals) and the session prefix.
    pub fn open(session: &str, process: &str, mode: Mode) -> Result<Self, KitError> {
        validate_session(session)?;
        set_log_level(LogLevel::Warn);
        let mut config = session_config(session)?;
        // A process that exits does not clean up the session's dead nodes: when several did
        // at once, the ones that came second found a node's details gone and fell back to
        // iceoryx2's global config (a warning in every log). A restarted process cleans up
        // at its start, and the launcher removes the session's entries at its end.
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        let node = NodeBuilder::new()
            .name(
                &NodeName::new(process)
                    .map_err(|e| KitError::ipc(format!("node name {process:?}"), e))?,
            )
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| KitError::ipc("cannot create the iceoryx2 node", e))?;
        // A crashed process of this session (one being restarted) left its node behind: remove
        // it, so that its ports free their slots (one publisher per service).
        let cleaned = node.try_cleanup_dead_nodes();
        if cleaned.cleanups > 0 {
            tracing::info!(
                nodes = cleaned.cleanups,
                "removed the resources of dead nodes"
            );
        }
        let wake = crate::wake::WakePage::open(session)?;
        Ok(Self {
            node,
            mode,
            name: process.to_string(),
            wake,
        })
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        service: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, Header>,
        KitError,
    > {
        let name: ServiceName = service
            .try_into()
            .map_err(|e| KitError::ipc(format!("service name {service:?}"), e))?;
        use iceoryx2::service::builder::publish_subscribe::{
            PublishSubscribeCreateError as C, PublishSubscribeOpenError as O,
        };
        let builder = || {
            self.node
                .service_builder(&name)
                .publish_subscribe::<T>()
                .user_header::<Header>()
                .enable_safe_overflow(self.mode == Mode::Realtime)
                .subscriber_max_buffer_size(MAX_BUFFER)
                .subscriber_max_borrowed_samples(4)
                // A process that joins late (a restart) gets the latest sample of each
                // input, delivered when the publisher next looks at its connections.
                .history_size(1)
                .max_publishers(1)
                .max_subscribers(8)
                .max_nodes(16)
        };
        open_or_create_racing(
            service,
            || match builder().open() {
                Ok(f) => Attempt::Done(f),
                Err(O::DoesNotExist) => Attempt::Absent,
                Err(
                    e @ (O::HangsInCreation
                    | O::IsMarkedForDestruction
                    | O::ServiceInCorruptedState),
                ) => Attempt::Busy(format!("open: {e:?}")),
                Err(O::IncompatibleTypes) => Attempt::Fail(KitError::Layout {
                    service: service.to_string(),
                    detail: self.layout_mismatch::<T>(&name),
                }),
                Err(e) => Attempt::Fail(KitError::ipc(format!("service {service}"), e)),
            },
            || match builder().create() {
                Ok(f) => Attempt::Done(f),
                // Corrupted: its dynamic part exists while a dead node's cleanup removes it.
                Err(
                    e @ (C::AlreadyExists
                    | C::IsBeingCreatedByAnotherInstance
                    | C::ServiceInCorruptedState),
                ) => Attempt::Busy(format!("create: {e:?}")),
                Err(e) => Attempt::Fail(KitError::ipc(format!("service {service}"), e)),
            },
            || self.node.try_cleanup_dead_nodes().cleanups,
            RaceLimits::default(),
        )
    }

    /// Opens or creates every service of the session ([`topology::SERVICES`] and each
    /// process's statistics) and holds them until the returned value is dropped. The launcher
    /// does this before it starts any process: the processes then only open services that
    /// exist, so no two of them race to create one, and a service outlives a restart of every
    /// process that uses it.
    ///
    /// [`topology::SERVICES`]: acts_shm_types::topology::SERVICES
    pub fn create_services(&self) -> Result<SessionServices, KitError> {
        use acts_shm_types::topology;
        use acts_shm_types::{Actuation, CycleStats, HapticCommand, PlantState, Reference};
        fn hold<T: Debug + ZeroCopySend + 'static>(
            s: &Session,
            name: &str,
            sample: &str,
            held: &mut Vec<Box<dyn std::any::Any>>,
        ) -> Result<(), KitError> {
            let ours = acts_shm_types::type_name_of::<T>();
            if sample != ours {
                return Err(KitError::ipc(
                    format!("service {name}"),
                    format!("the topology says it carries {sample}, the kit would create {ours}"),
                ));
            }
            held.push(Box::new(s.pubsub::<T>(name)?));
            Ok(())
        }
        let mut held = Vec::new();
        for spec in topology::SERVICES {
            let typed = match spec.name {
                n if n == topology::HAPTIC_COMMAND.name => hold::<HapticCommand>,
                n if n == topology::REFERENCE.name => hold::<Reference>,
                n if n == topology::ACTUATION.name => hold::<Actuation>,
                n if n == topology::PLANT_STATE.name => hold::<PlantState>,
                n => {
                    return Err(KitError::ipc(
                        format!("service {n}"),
                        "the kit knows no sample type for it (add it to create_services)",
                    ));
                }
            };
            typed(self, spec.name, (spec.sample)(), &mut held)?;
        }
        for p in topology::PROCESSES {
            hold::<CycleStats>(
                self,
                &topology::stats_service(p.name),
                acts_shm_types::type_name_of::<CycleStats>(),
                &mut held,
            )?;
        }
        Ok(SessionServices { _held: held })
    }

    /// What the service carries against what this build sends, for [`KitError::Layout`].
    fn layout_mismatch<T: ZeroCopySend>(&self, name: &ServiceName) -> String {
        use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Static;
        let ours = format!(
            "this build has {} ({} bytes) with header {}",
            acts_shm_types::type_name_of::<T>(),
            core::mem::size_of::<T>(),
            acts_shm_types::type_name_of::<Header>()
        );
        let theirs =
            ipc::Service::details(name, self.node.config(), MessagingPattern::PublishSubscribe)
                .ok()
                .flatten()
                .and_then(|d| match d.static_details.messaging_pattern() {
                    Static::PublishSubscribe(ps) => {
                        let t = ps.message_type_details();
                        Some(format!(
                            "the service carries {} ({} bytes) with header {}",
                            t.payload.type_name(),
                            t.payload.size(),
                            t.user_header.type_name()
                        ))
                    }
                    _ => None,
                });
        match theirs {
            Some(t) => format!("{t}, {ours}"),
            None => ours,
        }
    }

    /// Subscribes to `service`; `buffer` samples are kept (take [`CONTROL_BUFFER`] unless you
    /// must see every sample, as the monitor does).
    pub fn subscribe<T: Debug + ZeroCopySend + 'static>(
        &self,
        service: &str,
        buffer: usize,
    ) -> Result<Input<T>, KitError> {
        let ps = self.pubsub::<T>(service)?;
        let subscriber = ps
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, MAX_BUFFER))
            .create()
            .map_err(|e| KitError::ipc(format!("subscriber of {service}"), e))?;
        Ok(Input {
            service: service.to_string(),
            factory: ps,
            subscriber,
            wake: self.wake.word(service),
            armed: Cell::new(0),
            latest: RefCell::new(None),
            arrival: Cell::new(None),
            newest_invalid: Cell::new(false),
            received: Cell::new(0),
            dropped: Cell::new(0),
            rejected: Cell::new(0),
        })
    }

    /// Publishes on `service`; `subscribers` is how many readers the ready barrier waits for.
    pub fn publish<T: Debug + ZeroCopySend + Default + 'static>(
        &self,
        service: &str,
        subscribers: usize,
    ) -> Result<Output<T>, KitError> {
        let ps = self.pubsub::<T>(service)?;
        let strategy = match self.mode {
            Mode::Lockstep => BackpressureStrategy::RetryUntilDelivered,
            Mode::Realtime => BackpressureStrategy::DiscardData,
        };
        let publisher = ps
            .publisher_builder()
            .max_loaned_samples(2)
            .backpressure_strategy(strategy)
            .create()
            .map_err(|e| KitError::ipc(format!("publisher of {service}"), e))?;
        Ok(Output {
            service: service.to_string(),
            factory: ps,
            publisher,
            wake: self.wake.word(service),
            expected_subscribers: subscribers,
            seq: 0,
            known_subscribers: std::cell::Cell::new(0),
            short: 0,
            short_run: 0,
        })
    }
}

/// The services of a session, held open by [`Session::create_services`].
pub struct SessionServices {
    _held: Vec<Box<dyn std::any::Any>>,
}

/// How long an open-or-create races the session's other processes.
#[derive(Clone, Copy)]
struct RaceLimits {
    /// Retried this long (default well inside the ready barrier's 20 s).
    give_up: Duration,
    /// After this long, dead nodes are looked for now and then: a creator that died half-way
    /// leaves a service that hangs in creation until its node is cleaned up.
    cleanup_after: Duration,
}

impl Default for RaceLimits {
    fn default() -> Self {
        Self {
            give_up: Duration::from_secs(10),
            cleanup_after: Duration::from_secs(1),
        }
    }
}

/// One try at opening or at creating a service.
enum Attempt<R> {
    Done(R),
    /// Open only: nobody has begun to create it.
    Absent,
    /// Another process is creating or removing it right now: try again.
    Busy(String),
    Fail(KitError),
}

/// Opens `service`, or creates it when it is absent, while other processes of the session do
/// the same. iceoryx2 0.10's own `open_or_create` gives up after its creation timeout (1 s)
/// with the oldest error it kept, which can name a state long gone (`DoesNotExist` while the
/// service in fact hangs in creation); this loop keeps every state it saw, so a failure names
/// them. A race that lasts `cleanup_after` has dead nodes cleaned up (`cleanup`), a quarter of
/// that apart.
fn open_or_create_racing<R>(
    service: &str,
    mut open: impl FnMut() -> Attempt<R>,
    mut create: impl FnMut() -> Attempt<R>,
    mut cleanup: impl FnMut() -> u64,
    limits: RaceLimits,
) -> Result<R, KitError> {
    let start = std::time::Instant::now();
    let mut seen = RaceLog::default();
    let mut last_cleanup: Option<std::time::Instant> = None;
    loop {
        let step = match open() {
            Attempt::Absent => {
                seen.note("open: DoesNotExist");
                create()
            }
            a => a,
        };
        match step {
            Attempt::Done(r) => {
                if !seen.runs.is_empty() {
                    let waited = start.elapsed();
                    if waited >= limits.cleanup_after {
                        tracing::info!(service, waited_ms = waited.as_millis() as u64, states = %seen, "service opened after a start-up race");
                    } else {
                        tracing::debug!(service, waited_us = waited.as_micros() as u64, states = %seen, "service opened after a start-up race");
                    }
                }
                return Ok(r);
            }
            Attempt::Fail(e) => return Err(e),
            Attempt::Absent => seen.note("create: absent"),
            Attempt::Busy(state) => seen.note(&state),
        }
        if start.elapsed() >= limits.give_up {
            return Err(KitError::Ipc {
                what: format!("service {service}"),
                detail: format!(
                    "neither opened nor created in {:.1} s; it was, in order: {seen}",
                    start.elapsed().as_secs_f64()
                ),
            });
        }
        // Rate-limited: a cleanup lists every node of the session.
        if start.elapsed() >= limits.cleanup_after
            && last_cleanup.is_none_or(|t| t.elapsed() >= limits.cleanup_after / 4)
        {
            last_cleanup = Some(std::time::Instant::now());
            let removed = cleanup();
            if removed > 0 {
                tracing::warn!(
                    service,
                    nodes = removed,
                    "removed dead nodes while the service hung"
                );
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The states an open-or-create went through: each run of one state with its length, the
/// first [`RaceLog::KEPT`] runs kept.
#[derive(Default)]
struct RaceLog {
    runs: Vec<(String, u32)>,
    /// Runs past the kept ones.
    more: u32,
    current: String,
}

impl RaceLog {
    const KEPT: usize = 16;

    fn note(&mut self, state: &str) {
        if self.current == state {
            if let Some((_, n)) = self.runs.last_mut().filter(|_| self.more == 0) {
                *n += 1;
            }
            return;
        }
        tracing::debug!(state, "service start-up race");
        state.clone_into(&mut self.current);
        if self.runs.len() < Self::KEPT {
            self.runs.push((state.to_string(), 1));
        } else {
            self.more += 1;
        }
    }
}

impl std::fmt::Display for RaceLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, (s, n)) in self.runs.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{s} x{n}")?;
        }
        if self.more > 0 {
            write!(
                f,
                ", and {} more changes, ending in {}",
                self.more, self.current
            )?;
        }
        Ok(())
    }
}

/// Realtime liveness: one blackboard per process incarnation (`acts/heartbeat/<process>/<pid>`)
/// with one entry, which the process overwrites after every cycle (a store into shared memory:
/// no loan, no event, no allocation) and the launcher polls. Per pid, because iceoryx2 0.10
/// keeps an entry's writer claim in shared memory and does not release it when the writer's
/// process dies: a restarted process could not write the entry of its predecessor.
const BEAT_KEY: u64 = 0;
const BEAT_READERS: usize = 4;
const BEAT_NODES: usize = 8;

type Board = iceoryx2::service::port_factory::blackboard::PortFactory<ipc::Service, u64>;

impl Session {
    /// The heartbeat board of `process` running as `pid`: opened, or created by whichever of
    /// the process and the launcher comes first (without a launcher, the process).
    fn board(&self, process: &str, pid: u32) -> Result<Board, KitError> {
        use iceoryx2::service::builder::blackboard::{
            BlackboardCreateError as C, BlackboardOpenError as O,
        };
        let service = format!(
            "{}{process}/{pid}",
            acts_shm_types::topology::HEARTBEAT_PREFIX
        );
        let name: ServiceName = service
            .as_str()
            .try_into()
            .map_err(|e| KitError::ipc(format!("service name {service:?}"), e))?;
        // Opener and creator race (the launcher and the process).
        open_or_create_racing(
            &service,
            || match self
                .node
                .service_builder(&name)
                .blackboard_opener::<u64>()
                .max_readers(BEAT_READERS)
                .max_nodes(BEAT_NODES)
                .open()
            {
                Ok(b) => Attempt::Done(b),
                Err(O::DoesNotExist) => Attempt::Absent,
                Err(e @ (O::IsMarkedForDestruction | O::HangsInCreation)) => {
                    Attempt::Busy(format!("open: {e:?}"))
                }
                Err(e) => Attempt::Fail(KitError::ipc(format!("heartbeat {service}"), e)),
            },
            || match self
                .node
                .service_builder(&name)
                .blackboard_creator::<u64>()
                .max_readers(BEAT_READERS)
                .max_nodes(BEAT_NODES)
                .add_with_default::<acts_shm_types::Heartbeat>(BEAT_KEY)
                .create()
            {
                Ok(b) => Attempt::Done(b),
                Err(e @ (C::AlreadyExists | C::IsBeingCreatedByAnotherInstance)) => {
                    Attempt::Busy(format!("create: {e:?}"))
                }
                Err(e) => Attempt::Fail(KitError::ipc(format!("heartbeat {service}"), e)),
            },
            || self.node.try_cleanup_dead_nodes().cleanups,
            RaceLimits::default(),
        )
    }

    /// The heartbeat this process (`process`) writes (its cycle loop, realtime).
    pub fn heartbeat_writer(&self, process: &str) -> Result<HeartbeatWriter, KitError> {
        let pid = std::process::id();
        let board = self.board(process, pid)?;
        let writer = board
            .writer_builder()
            .create()
            .map_err(|e| KitError::ipc(format!("heartbeat writer of {process} ({pid})"), e))?;
        let entry = writer
            .entry::<acts_shm_types::Heartbeat>(&BEAT_KEY)
            .map_err(|e| KitError::ipc(format!("heartbeat entry of {process} ({pid})"), e))?;
        Ok(HeartbeatWriter {
            entry,
            _writer: writer,
            _board: board,
        })
    }

    /// The heartbeat of `process` running as `pid`, read (the launcher's stall watch).
    pub fn heartbeat_reader(&self, process: &str, pid: u32) -> Result<HeartbeatReader, KitError> {
        let board = self.board(process, pid)?;
        let reader = board
            .reader_builder()
            .create()
            .map_err(|e| KitError::ipc(format!("heartbeat reader of {process}"), e))?;
        let entry = reader
            .entry::<acts_shm_types::Heartbeat>(&BEAT_KEY)
            .map_err(|e| KitError::ipc(format!("heartbeat entry of {process} ({pid})"), e))?;
        Ok(HeartbeatReader {
            entry,
            _reader: reader,
            _board: board,
        })
    }
}

/// Writes this process's heartbeat (fields drop in order: the entry before its writer).
pub struct HeartbeatWriter {
    entry: iceoryx2::port::writer::EntryHandleMut<ipc::Service, u64, acts_shm_types::Heartbeat>,
    _writer: iceoryx2::port::writer::Writer<ipc::Service, u64>,
    _board: Board,
}

impl HeartbeatWriter {
    /// Overwrites the heartbeat: a copy into shared memory, no allocation.
    pub fn beat(&self, beat: acts_shm_types::Heartbeat) {
        self.entry.update_with_copy(beat);
    }
}

/// Reads a process's heartbeat.
pub struct HeartbeatReader {
    entry: iceoryx2::port::reader::EntryHandle<ipc::Service, u64, acts_shm_types::Heartbeat>,
    _reader: iceoryx2::port::reader::Reader<ipc::Service, u64>,
    _board: Board,
}

impl HeartbeatReader {
    /// The newest heartbeat (all zero before the first).
    pub fn read(&self) -> acts_shm_types::Heartbeat {
        *self.entry.get()
    }
}

/// A typed input that keeps its latest valid sample borrowed (zero-copy) until a newer valid
/// one arrives.
pub struct Input<T: Debug + ZeroCopySend + 'static> {
    pub service: String,
    factory:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, Header>,
    subscriber: Subscriber<ipc::Service, T, Header>,
    wake: crate::wake::Word,
    /// The wake word's value when the subscriber was last looked at (see "Waking").
    armed: Cell<u32>,
    latest: RefCell<Option<Sample<ipc::Service, T, Header>>>,
    /// Header of the newest sample received, valid or not (what paces an input-driven cycle).
    arrival: Cell<Option<Header>>,
    newest_invalid: Cell<bool>,
    received: Cell<u64>,
    /// Samples that were overtaken before this process looked at them.
    dropped: Cell<u64>,
    /// Samples that failed validation.
    rejected: Cell<u64>,
}

/// What the cycle loop needs of any input, whatever its payload type.
pub trait InputPort {
    fn service(&self) -> &str;
    /// Drains the subscriber and keeps the newest valid sample; true when any new one arrived.
    fn refresh(&self) -> Result<bool, KitError>;
    /// Stamp of the latest valid sample.
    fn stamp(&self) -> Option<InputStamp>;
    /// Header of the latest valid sample.
    fn header(&self) -> Option<Header>;
    /// Header of the newest sample received, valid or not.
    fn arrival(&self) -> Option<Header>;
    /// Waits up to `timeout` for a sample sent since the last `refresh` (the publisher wakes the
    /// service's word); a signal ends the wait early.
    fn wait_notified(&self, timeout: Duration) -> Result<(), KitError>;
    /// Spins up to `limit` for a sample sent since the last `refresh`; true when one was (see
    /// [`crate::wake::Word::spin`]).
    fn spin(&self, limit: Duration) -> bool;
    fn has_publisher(&self) -> bool;
}

impl<T: Debug + ZeroCopySend + 'static> Input<T> {
    /// The latest valid payload, borrowed until the next refresh.
    pub fn borrow(&self) -> Option<Ref<'_, T>> {
        Ref::filter_map(self.latest.borrow(), |o| o.as_ref().map(|s| s.payload())).ok()
    }

    /// The newest sample received failed validation.
    pub fn newest_invalid(&self) -> bool {
        self.newest_invalid.get()
    }

    pub fn rejected(&self) -> u64 {
        self.rejected.get()
    }

    /// The latest valid payload, if any arrived.
    pub fn with<R>(&self, f: impl FnOnce(&T, &Header) -> R) -> Option<R> {
        self.latest
            .borrow()
            .as_ref()
            .map(|s| f(s.payload(), s.user_header()))
    }

    /// Takes every queued sample in order (the monitor sees each one).
    pub fn drain(&self, mut f: impl FnMut(&T, &Header)) -> Result<usize, KitError> {
        self.armed.set(self.wake.arm());
        let mut n = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(s)) => {
                    f(s.payload(), s.user_header());
                    n += 1;
                    self.received.set(self.received.get() + 1);
                    *self.latest.borrow_mut() = Some(s);
                }
                Ok(None) => return Ok(n),
                Err(e) => return Err(KitError::ipc(format!("receive on {}", self.service), e)),
            }
        }
    }

    pub fn received(&self) -> u64 {
        self.received.get()
    }

    pub fn dropped(&self) -> u64 {
        self.dropped.get()
    }
}

impl<T: Debug + ZeroCopySend + Validate + 'static> InputPort for Input<T> {
    fn service(&self) -> &str {
        &self.service
    }

    fn refresh(&self) -> Result<bool, KitError> {
        self.armed.set(self.wake.arm());
        let mut fresh = false;
        loop {
            match self.subscriber.receive() {
                Ok(Some(s)) => {
                    if fresh {
                        self.dropped.set(self.dropped.get() + 1);
                    }
                    fresh = true;
                    self.received.set(self.received.get() + 1);
                    self.arrival.set(Some(*s.user_header()));
                    let withheld = s.user_header().flags & acts_shm_types::FLAG_WITHHELD != 0;
                    if withheld {
                        // Nothing to act on: as missing, not as broken (not counted refused).
                        self.newest_invalid.set(true);
                        continue;
                    }
                    match s.payload().validate() {
                        Ok(()) => {
                            self.newest_invalid.set(false);
                            // Drop the previous sample before holding the next (borrow limit).
                            *self.latest.borrow_mut() = Some(s);
                        }
                        Err(why) => {
                            self.newest_invalid.set(true);
                            let n = self.rejected.get() + 1;
                            self.rejected.set(n);
                            if n <= 5 || n.is_power_of_two() {
                                tracing::warn!(
                                    count = n,
                                    "{}: sample refused: {why}",
                                    self.service
                                );
                            }
                        }
                    }
                }
                Ok(None) => return Ok(fresh),
                Err(e) => return Err(KitError::ipc(format!("receive on {}", self.service), e)),
            }
        }
    }

    fn stamp(&self) -> Option<InputStamp> {
        self.header().map(|h| InputStamp {
            seq: h.seq,
            tick: h.tick,
            publish_ns: h.publish_ns,
        })
    }

    fn header(&self) -> Option<Header> {
        self.latest.borrow().as_ref().map(|s| *s.user_header())
    }

    fn arrival(&self) -> Option<Header> {
        self.arrival.get()
    }

    fn wait_notified(&self, timeout: Duration) -> Result<(), KitError> {
        // A signal (SIGSTOP/SIGCONT) or a changed word ends the sleep: the caller looks again.
        self.wake
            .wait(self.armed.get(), timeout)
            .map_err(|e| KitError::ipc(format!("wait on {}", self.service), e))
    }

    fn spin(&self, limit: Duration) -> bool {
        self.wake.spin(self.armed.get(), limit)
    }

    fn has_publisher(&self) -> bool {
        self.factory.dynamic_config().number_of_publishers() > 0
    }
}

/// A typed output: loans a sample, lets the caller fill it in place, sends and notifies.
pub struct Output<T: Debug + ZeroCopySend + Default + 'static> {
    pub service: String,
    factory:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, Header>,
    publisher: Publisher<ipc::Service, T, Header>,
    wake: crate::wake::Word,
    expected_subscribers: usize,
    seq: u64,
    /// Subscribers seen at the last look at the connections.
    known_subscribers: std::cell::Cell<usize>,
    /// Samples that reached fewer readers than the service has ([`Output::short`]).
    short: u64,
    /// Length of the current run of them (a run is logged at its start and at its end, or
    /// when the output is dropped).
    short_run: u64,
}

impl<T: Debug + ZeroCopySend + Default + 'static> Output<T> {
    /// Fills a loaned sample with `fill` and sends it. The header's `seq` and `publish_ns` are
    /// set here; `header` gives tick, origin, flags and input stamps. An `origin_ns` of
    /// `u64::MAX` makes this sample the origin of a chain (its own stamp).
    pub fn publish(
        &mut self,
        mut header: Header,
        fill: impl FnOnce(&mut T),
    ) -> Result<(), KitError> {
        let mut sample = self
            .publisher
            .loan()
            .map_err(|e| KitError::ipc(format!("loan on {}", self.service), e))?;
        fill(sample.payload_mut());
        header.seq = self.seq;
        header.publish_ns = now_ns();
        if header.origin_ns == u64::MAX {
            // An origin sample (operator command): its own stamp starts the chain.
            header.origin_ns = header.publish_ns;
            header.origin_seq = header.seq;
        }
        *sample.user_header_mut() = header;
        let delivered = sample
            .send()
            .map_err(|e| KitError::ipc(format!("send on {}", self.service), e))?;
        self.count_delivery(delivered);
        self.seq += 1;
        self.wake.wake();
        Ok(())
    }

    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Samples that reached fewer readers than the service has. Even in lockstep iceoryx2
    /// skips a reader whose queue is full while that reader has not yet attached its end of a
    /// new connection (it would otherwise wait on a reader that may never come): a monitor
    /// that stalls just as a publisher joins misses samples. Also counted: samples sent while
    /// a dead reader is still listed.
    pub fn short(&self) -> u64 {
        self.short
    }

    fn count_delivery(&mut self, delivered: usize) {
        // Counted after the send: a reader that registers in between is counted as missed (it
        // gets the sample as history when it connects).
        let readers = self.subscribers();
        if delivered < readers {
            self.short += 1;
            if self.short_run == 0 {
                tracing::warn!(
                    "{}: sample {} reached {delivered} of {readers} readers (a reader stalled \
                     before it attached, or died)",
                    self.service,
                    self.seq
                );
            }
            self.short_run += 1;
        } else if self.short_run > 0 {
            tracing::warn!(
                "{}: every reader has samples again from sample {} on; the {} before it each \
                 missed a reader ({} in all)",
                self.service,
                self.seq,
                self.short_run,
                self.short
            );
            self.short_run = 0;
        }
    }

    fn connect(&self) -> Result<bool, KitError> {
        self.publisher
            .update_connections()
            .map_err(|e| KitError::ipc(format!("connections of {}", self.service), e))?;
        let n = self.subscribers();
        self.known_subscribers.set(n);
        Ok(n >= self.expected_subscribers)
    }

    /// Connects subscribers that joined since the last publish (a restarted reader): they
    /// get the latest sample (the service's history) and a notification, so that in lockstep
    /// a restarted process finds the sample the chain waits on instead of waiting for one
    /// that will only come after its own.
    pub fn welcome_late_joiners(&self) -> Result<(), KitError> {
        let before = self.known_subscribers.get();
        self.connect()?;
        if self.subscribers() > before {
            self.wake.wake();
        }
        Ok(())
    }
}

impl<T: Debug + ZeroCopySend + Default + 'static> Drop for Output<T> {
    fn drop(&mut self) {
        if self.short_run > 0 {
            tracing::warn!(
                "{}: the last {} samples each missed a reader ({} in all)",
                self.service,
                self.short_run,
                self.short
            );
        }
    }
}

/// What the ready barrier needs of an output.
pub trait OutputPort {
    fn service(&self) -> &str;
    fn ready(&self) -> Result<bool, KitError>;
    fn describe(&self) -> String;
}

impl<T: Debug + ZeroCopySend + Default + 'static> OutputPort for Output<T> {
    fn service(&self) -> &str {
        &self.service
    }
    fn ready(&self) -> Result<bool, KitError> {
        self.connect()
    }
    fn describe(&self) -> String {
        format!(
            "{} has {} of {} subscribers",
            self.service,
            self.subscribers(),
            self.expected_subscribers
        )
    }
}

/// Waits until every output has its subscribers and every input its publisher: iceoryx2
/// connects lazily and a sample sent before its reader exists is lost.
pub fn ready_barrier(
    outputs: &[&dyn OutputPort],
    inputs: &[&dyn InputPort],
    timeout: Duration,
    shutdown: &crate::shutdown::Shutdown,
) -> Result<(), KitError> {
    let start = std::time::Instant::now();
    loop {
        let mut missing = Vec::new();
        for o in outputs {
            if !o.ready()? {
                missing.push(o.describe());
            }
        }
        for i in inputs {
            if !i.has_publisher() {
                missing.push(format!("{} has no publisher", i.service()));
            }
        }
        if missing.is_empty() {
            return Ok(());
        }
        if shutdown.requested() {
            return Err(KitError::Barrier(
                "shutdown requested before the session started".into(),
            ));
        }
        if start.elapsed() > timeout {
            return Err(KitError::Barrier(format!(
                "ready barrier timed out after {:.1} s: {} (is every process of the session running?)",
                timeout.as_secs_f64(),
                missing.join("; ")
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[cfg(test)]
mod tests {
    use super::{Attempt, RaceLimits, open_or_create_racing};
    use crate::KitError;
    use std::cell::Cell;
    use std::time::Duration;

    const SHORT: RaceLimits = RaceLimits {
        give_up: Duration::from_millis(60),
        cleanup_after: Duration::from_millis(20),
    };

    #[test]
    fn an_absent_service_is_created_and_a_lost_creation_race_opens_it() {
        let opens = Cell::new(0);
        let creates = Cell::new(0);
        let r = open_or_create_racing(
            "s",
            || {
                opens.set(opens.get() + 1);
                if opens.get() == 1 {
                    Attempt::Absent
                } else {
                    Attempt::Done(7)
                }
            },
            || {
                creates.set(creates.get() + 1);
                Attempt::Busy("create: AlreadyExists".into())
            },
            || 0,
            SHORT,
        );
        assert_eq!((r.ok(), opens.get(), creates.get()), (Some(7), 2, 1));
    }

    #[test]
    fn another_error_is_returned_at_once() {
        let opens = Cell::new(0);
        let r: Result<u32, _> = open_or_create_racing(
            "s",
            || {
                opens.set(opens.get() + 1);
                Attempt::Fail(KitError::ipc("service s", "IncompatibleTypes"))
            },
            || unreachable!("an incompatible service is not created"),
            || 0,
            SHORT,
        );
        assert!(r.is_err());
        assert_eq!(opens.get(), 1);
    }

    #[test]
    fn a_service_that_keeps_hanging_names_every_state_it_was_in() {
        let opens = Cell::new(0);
        let cleanups = Cell::new(0);
        let r: Result<u32, _> = open_or_create_racing(
            "acts/plant_state",
            || {
                opens.set(opens.get() + 1);
                if opens.get() == 1 {
                    Attempt::Absent
                } else {
                    Attempt::Busy("open: HangsInCreation".into())
                }
            },
            || Attempt::Busy("create: AlreadyExists".into()),
            || {
                cleanups.set(cleanups.get() + 1);
                0
            },
            SHORT,
        );
        let e = r.expect_err("gives up").to_string();
        // The oldest state alone (what iceoryx2's own loop reports) would say DoesNotExist.
        assert!(
            e.contains("acts/plant_state")
                && e.contains(
                    "open: DoesNotExist x1, create: AlreadyExists x1, open: HangsInCreation x"
                ),
            "{e}"
        );
        assert!(cleanups.get() >= 1, "dead nodes were never looked for");
    }

    #[test]
    fn a_hang_that_a_dead_node_cleanup_ends_then_opens() {
        let cleaned = Cell::new(false);
        let r = open_or_create_racing(
            "s",
            || {
                if cleaned.get() {
                    Attempt::Done(3)
                } else {
                    Attempt::Busy("open: HangsInCreation".into())
                }
            },
            || unreachable!(),
            || {
                cleaned.set(true);
                1
            },
            RaceLimits {
                give_up: Duration::from_secs(5),
                ..SHORT
            },
        );
        assert_eq!(r.ok(), Some(3));
    }
}
