//! The bridge process: joins the two sides of a session over Zenoh.
//!
//! Each side keeps its own iceoryx2 session (zero-copy inside); the bridge is the one process
//! that talks to the other side. On the station it reads the operator command and the haptic
//! process's statistics and publishes the plant state it receives; on the vehicle the reverse.
//! Two threads, one per direction, each with its own iceoryx2 node:
//! - out: waits on the local publisher's event, frames every new sample and puts it on Zenoh
//!   (express, real-time priority; realtime drops under congestion, lockstep blocks);
//! - in: takes frames off its Zenoh subscriber, passes them through the injected impairment
//!   ([`crate::impair`]), counts them ([`crate::link`]) and republishes the fresh ones with
//!   their headers (tick, origin stamp: the station measures the chain through the link).
//!
//! A silent link is the receivers' business, as for a stalled process: the generator holds on
//! a command older than `processes.generator.stale_ms`, the haptic loop fades its force on a
//! plant state older than `haptic.stale_ms`, and both ramp back in when samples return. The
//! bridge logs silences longer than [`SILENCE_MS`] and writes its view of the link to
//! `OUT/network-<role>.json` every second and at exit. It ends once the plant's last state
//! (`FLAG_END`) has passed, or on Ctrl-C / SIGTERM.

use crate::link::{LinkStats, Liveness, Verdict};
use crate::playout::Playout;
use crate::secure::{TlsFiles, check_endpoints};
use crate::wire::{Kind, LinkHeader, decode, encode};
use acts_kit::clock::now_ns;
use acts_kit::impair::{DelayLine, Impairment};
use acts_kit::ipc::ready_barrier;
use acts_kit::{Input, InputPort, KitError, Mode, Output, Process, Session};
use acts_shm_types::topology::{self, Side};
use acts_shm_types::{CycleStats, FLAG_END, HapticCommand, Header, PlantState};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};

/// A link silent for longer than this (ms) is logged and counted.
pub const SILENCE_MS: f64 = 20.0;
/// How long each wait is at most, so that a shutdown is seen (ms).
const POLL_MS: u64 = 1;
/// Frames Zenoh's callback may queue for the receiving thread.
const CHANNEL_FRAMES: usize = 256;
/// How often the vehicle's bridge sends the plant's last state again.
const END_REPEATS: usize = 5;
/// How long the station's bridge waits for the haptic process's last statistics.
const FINAL_GRACE: Duration = Duration::from_secs(2);

/// `acts-bridge`: the process's command line.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    version,
    about = "acts bridge: joins a station and a vehicle over Zenoh (normally started by scripts/launch.sh --role)"
)]
pub struct BridgeArgs {
    #[command(flatten)]
    pub kit: acts_kit::Args,
    /// Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long)]
    pub listen: Vec<String>,
    /// Zenoh endpoint of the other side to connect to, e.g. tcp/HOST:7447 (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Name both sides share: the Zenoh keys are acts/<link>/... .
    #[arg(long, default_value = "acts")]
    pub link: String,
    /// Mutual TLS with the certificates in DIR (ca.pem, <role>.pem, <role>.key, made by
    /// scripts/make-certs.sh); endpoints are then quic/HOST:PORT (QUIC carries the TLS).
    #[arg(long, value_name = "DIR")]
    pub tls: Option<PathBuf>,
}

#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Kit(#[from] KitError),
    #[error("--role all: a bridge joins a station and a vehicle (--role station or vehicle)")]
    NoSide,
    #[error("{0}")]
    Args(String),
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn zerr(what: &str) -> impl Fn(zenoh::Error) -> BridgeError + '_ {
    move |e| BridgeError::Zenoh(format!("{what}: {e}"))
}

/// What the two threads share: the echo of the newest frame received, and the end.
#[derive(Default)]
struct Shared {
    /// The peer's `sent_ns` of the newest frame passed on, and when (our clock).
    echo_ns: AtomicU64,
    echo_at_ns: AtomicU64,
    /// The plant's last state has passed (either direction), or a thread failed.
    ended: AtomicBool,
}

impl Shared {
    fn link_header(&self, seq: u64) -> LinkHeader {
        let now = now_ns();
        let echo = self.echo_ns.load(Ordering::Acquire);
        let at = self.echo_at_ns.load(Ordering::Acquire);
        LinkHeader {
            seq,
            sent_ns: now,
            echo_ns: echo,
            echo_held_ns: if echo == 0 { 0 } else { now.saturating_sub(at) },
            ..Default::default()
        }
    }
}

/// The Zenoh config of one side: a peer that goes only where told (`listen`, `connect`),
/// with mutual TLS when given the certificates.
pub fn zenoh_config(
    listen: &[String],
    connect: &[String],
    tls: Option<&TlsFiles>,
) -> Result<zenoh::Config, BridgeError> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, key: &str, v: String| {
        c.insert_json5(key, &v)
            .map_err(|e| BridgeError::Zenoh(format!("config {key} = {v}: {e}")))
    };
    let endpoints: Vec<String> = listen.iter().chain(connect).cloned().collect();
    check_endpoints(&endpoints, tls.is_some()).map_err(BridgeError::Args)?;
    if let Some(t) = tls {
        for (k, v) in t.zenoh_entries() {
            set(&mut c, &k, v)?;
        }
    }
    set(&mut c, "mode", "\"peer\"".into())?;
    // Only where told: no multicast scouting, no listening on every interface.
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    set(&mut c, "listen/endpoints", list(listen))?;
    set(&mut c, "connect/endpoints", list(connect))?;
    Ok(c)
}

fn zenoh_session(a: &BridgeArgs, side: Side) -> Result<zenoh::Session, BridgeError> {
    let tls = match &a.tls {
        Some(dir) => Some(TlsFiles::of(dir, side).map_err(BridgeError::Args)?),
        None => None,
    };
    let c = zenoh_config(&a.listen, &a.connect, tls.as_ref())?;
    zenoh::open(c).wait().map_err(zerr("open"))
}

/// Runs the bridge until the session ends. See the module doc.
pub fn run(a: BridgeArgs) -> Result<(), BridgeError> {
    let side = a.kit.role.side();
    if side == Side::All {
        return Err(BridgeError::NoSide);
    }
    if a.listen.is_empty() && a.connect.is_empty() {
        return Err(BridgeError::Args(
            "give --listen or --connect (a Zenoh endpoint such as tcp/127.0.0.1:7447)".into(),
        ));
    }
    // The config's [link], injected on what this side receives.
    let cfg = acts_config::Config::load(&a.kit.config).map_err(KitError::from)?;
    // Each direction its own draws.
    let seed = match side {
        Side::Vehicle => cfg.seed.wrapping_add(1),
        _ => cfg.seed,
    };
    let impairment = Impairment::of(&cfg.link, seed);
    let cycle_ns = (cfg.plant.dt * 1e9).round() as u64;
    // Zenoh's I/O threads start here, before the real-time options: they stay at the normal
    // policy, only the bridge's own two threads get its FIFO priority.
    let z = zenoh_session(&a, side)?;
    let p = Process::start(topology::BRIDGE, a.kit.clone(), false)?;
    tracing::info!(
        role = side.as_str(),
        listen = ?a.listen,
        connect = ?a.connect,
        link = %a.link,
        tls = a.tls.is_some(),
        "bridge up; injected: {impairment:?}"
    );
    let shared = Arc::new(Shared::default());
    let out_file = a
        .kit
        .out
        .clone()
        .map(|d| d.join(format!("network-{}.json", side.as_str())));
    let congestion = match a.kit.mode {
        Mode::Realtime => CongestionControl::Drop,
        Mode::Lockstep => CongestionControl::Block,
    };
    let receiving = {
        let (shared, session, mode, link) = (
            shared.clone(),
            a.kit.session.clone(),
            a.kit.mode,
            a.link.clone(),
        );
        let shutdown = p.shutdown.clone();
        let z = z.clone();
        std::thread::Builder::new()
            .name("bridge-in".into())
            .spawn(move || {
                let r = receive(
                    side, &z, &session, mode, &link, impairment, cycle_ns, &shared, &shutdown,
                    out_file,
                );
                shared.ended.store(true, Ordering::Release);
                r
            })
            .map_err(|e| BridgeError::Args(format!("cannot start the receiving thread: {e}")))?
    };
    let sent = send(side, &p, &z, &a.link, congestion, &shared);
    shared.ended.store(true, Ordering::Release);
    let received = receiving
        .join()
        .unwrap_or_else(|_| Err(BridgeError::Args("the receiving thread panicked".into())));
    let _ = z.close().wait();
    sent.and(received)
}

/// One kind of frame going out: its Zenoh publisher and its link sequence.
struct Outgoing<'a> {
    kind: Kind,
    zp: zenoh::pubsub::Publisher<'a>,
    seq: u64,
}

impl Outgoing<'_> {
    fn send<T: bytemuck::Pod>(
        &mut self,
        buf: &mut Vec<u8>,
        shared: &Shared,
        h: &Header,
        sample: &T,
    ) -> Result<(), BridgeError> {
        encode(buf, self.kind, shared.link_header(self.seq), h, sample);
        self.seq += 1;
        self.zp.put(&buf[..]).wait().map_err(zerr("put"))
    }

    /// Sends a session's last sample again, [`END_REPEATS`] times (a fresh link sequence each,
    /// so not taken for a duplicate): one frame lost on the way must not leave the other side
    /// waiting for an end that never comes. Then lets Zenoh flush before the session closes.
    fn send_again<T: bytemuck::Pod>(
        &mut self,
        buf: &mut Vec<u8>,
        shared: &Shared,
        h: &Header,
        sample: &T,
    ) {
        for _ in 0..END_REPEATS {
            std::thread::sleep(Duration::from_millis(20));
            if let Err(e) = self.send(buf, shared, h, sample) {
                tracing::warn!("{e}");
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Local samples out to the peer.
fn send(
    side: Side,
    p: &Process,
    z: &zenoh::Session,
    link: &str,
    congestion: CongestionControl,
    shared: &Shared,
) -> Result<(), BridgeError> {
    let outgoing = |kind: Kind| {
        // Statistics are few and the last of them is awaited: never dropped.
        let congestion = if kind == Kind::Stats {
            CongestionControl::Block
        } else {
            congestion
        };
        z.declare_publisher(kind.key(link))
            .congestion_control(congestion)
            .priority(Priority::RealTime)
            .express(true)
            .wait()
            .map(|zp| Outgoing { kind, zp, seq: 0 })
            .map_err(zerr("publisher"))
    };
    let s = &p.session;
    let mut buf = Vec::with_capacity(Kind::State.payload_len() + 256);
    match side {
        Side::Station => {
            let command: Input<HapticCommand> = s.subscribe(topology::HAPTIC_COMMAND.name, 64)?;
            let stats_name = topology::stats_service("haptic");
            let stats: Input<CycleStats> = s.subscribe(&stats_name, 64)?;
            p.barrier(&[], &[&command, &stats])?;
            let (mut zc, mut zs) = (outgoing(Kind::Command)?, outgoing(Kind::Stats)?);
            // Once the session has ended, the haptic process's last statistics (which the
            // vehicle's monitor waits for) still go out, for at most FINAL_GRACE.
            let mut last_stats: Option<(Header, CycleStats)> = None;
            let mut ended_at: Option<std::time::Instant> = None;
            while !p.shutdown.requested() && last_stats.is_none() {
                if shared.ended.load(Ordering::Acquire) {
                    let t = *ended_at.get_or_insert_with(std::time::Instant::now);
                    if t.elapsed() > FINAL_GRACE {
                        tracing::warn!("the haptic process's last statistics did not come");
                        break;
                    }
                }
                command.wait_notified(Duration::from_millis(POLL_MS))?;
                let mut failed = None;
                command.drain(|c, h| {
                    if let Err(e) = zc.send(&mut buf, shared, h, c) {
                        failed.get_or_insert(e);
                    }
                })?;
                stats.drain(|c, h| {
                    if let Err(e) = zs.send(&mut buf, shared, h, c) {
                        failed.get_or_insert(e);
                    }
                    if c.final_ != 0 {
                        last_stats = Some((*h, *c));
                    }
                })?;
                if let Some(e) = failed {
                    tracing::warn!("{e}");
                }
            }
            if let Some((h, c)) = last_stats {
                zs.send_again(&mut buf, shared, &h, &c);
            }
        }
        Side::Vehicle => {
            let state: Input<PlantState> = s.subscribe(topology::PLANT_STATE.name, 64)?;
            p.barrier(&[], &[&state])?;
            let mut zp = outgoing(Kind::State)?;
            let mut last: Option<(Header, PlantState)> = None;
            while !p.shutdown.requested() && last.is_none() {
                state.wait_notified(Duration::from_millis(POLL_MS))?;
                let mut failed = None;
                state.drain(|st, h| {
                    if let Err(e) = zp.send(&mut buf, shared, h, st) {
                        failed.get_or_insert(e);
                    }
                    if h.flags & FLAG_END != 0 {
                        last = Some((*h, *st));
                    }
                })?;
                if let Some(e) = failed {
                    tracing::warn!("{e}");
                }
            }
            if let Some((h, st)) = last {
                tracing::info!("the plant's last state is on its way to the station");
                zp.send_again(&mut buf, shared, &h, &st);
            }
        }
        Side::All => return Err(BridgeError::NoSide),
    }
    Ok(())
}

/// The local ports the received frames are published on (one of them per process: the size
/// difference between the variants does not matter).
#[allow(clippy::large_enum_variant)]
enum Outs {
    Station {
        state: Output<PlantState>,
    },
    Vehicle {
        command: Output<HapticCommand>,
        stats: Output<CycleStats>,
    },
}

/// Frames from the peer in to the local side.
#[allow(clippy::too_many_arguments)]
fn receive(
    side: Side,
    z: &zenoh::Session,
    session: &str,
    mode: Mode,
    link: &str,
    impairment: Impairment,
    cycle_ns: u64,
    shared: &Shared,
    shutdown: &acts_kit::shutdown::Shutdown,
    out_file: Option<PathBuf>,
) -> Result<(), BridgeError> {
    let keys: &[Kind] = match side {
        Side::Station => &[Kind::State],
        _ => &[Kind::Command, Kind::Stats],
    };
    let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<u8>>(CHANNEL_FRAMES);
    let subs = keys
        .iter()
        .map(|k| {
            let tx = tx.clone();
            z.declare_subscriber(k.key(link))
                .callback(move |sample| {
                    // Zenoh's thread: hand the bytes over, never block it.
                    let _ = tx.try_send(sample.payload().to_bytes().into_owned());
                })
                .wait()
                .map_err(zerr("subscriber"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    drop(tx);
    let s = Session::open(session, "bridge_in", mode)?;
    let local = |spec: &topology::ServiceSpec| side.local_readers(spec.readers);
    let outs = match side {
        Side::Station => Outs::Station {
            state: s.publish(topology::PLANT_STATE.name, local(&topology::PLANT_STATE))?,
        },
        _ => Outs::Vehicle {
            command: s.publish(
                topology::HAPTIC_COMMAND.name,
                local(&topology::HAPTIC_COMMAND),
            )?,
            stats: s.publish(&topology::stats_service("haptic"), 1)?,
        },
    };
    match &outs {
        Outs::Station { state } => ready_barrier(&[state], &[], Duration::from_secs(20), shutdown)?,
        Outs::Vehicle { command, stats } => {
            ready_barrier(&[command, stats], &[], Duration::from_secs(20), shutdown)?
        }
    }
    // Both streams in flight over the whole delay, one frame per cycle each, and what the
    // channel may hand over at once.
    let rate_hz = 1e9 / cycle_ns.max(1) as f64;
    let mut line = DelayLine::new(
        impairment,
        CHANNEL_FRAMES + 2 * impairment.frames_in_flight(rate_hz),
        Kind::State.payload_len() + 256,
    );
    // Commands reach the generator one per cycle, however they bunched on the way
    // (crate::playout), a little faster than the station sends them so no backlog stands;
    // 8 frames bound the delay it adds to 7 cycles.
    let mut playout = (side == Side::Vehicle)
        .then(|| Playout::new(8, Kind::Command.payload_len() + 256, cycle_ns * 9 / 10));
    let mut stats = LinkStats::default();
    let mut outs = outs;
    let silence_ns = (SILENCE_MS * 1e6) as u64;
    let mut next_write = now_ns();
    let mut end = false;
    let mut heard = false;
    // The vehicle keeps listening after the plant's end until the haptic process's last
    // statistics have come (its monitor waits for them), for at most FINAL_GRACE.
    let mut final_stats = false;
    let mut ended_at: Option<std::time::Instant> = None;
    let done = |ended_at: &mut Option<std::time::Instant>, final_stats: bool| {
        if !shared.ended.load(Ordering::Acquire) {
            return false;
        }
        let t = *ended_at.get_or_insert_with(std::time::Instant::now);
        side == Side::Station || final_stats || t.elapsed() > FINAL_GRACE
    };
    while !shutdown.requested() && !end && !done(&mut ended_at, final_stats) {
        let now = now_ns();
        let next = [
            line.next_due(),
            playout.as_ref().and_then(Playout::next_release),
        ]
        .into_iter()
        .flatten()
        .min();
        let wait = next
            .map_or(POLL_MS * 1_000_000, |d| d.saturating_sub(now))
            .min(POLL_MS * 1_000_000);
        match rx.recv_timeout(Duration::from_nanos(wait)) {
            Ok(bytes) => {
                line.push(now_ns(), &bytes);
                while let Ok(more) = rx.try_recv() {
                    line.push(now_ns(), &more);
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
        let now = now_ns();
        while line.pop_due(now, |bytes| {
            // Counted as they arrive; commands then wait their turn in the playout.
            let Some(kind) = account(bytes, now, &mut stats, shared, &mut heard) else {
                return;
            };
            if let Some(p) = playout.as_mut()
                && kind == Kind::Command
            {
                p.push(bytes);
                return;
            }
            let (last, fin) = republish(bytes, &mut outs);
            end |= last;
            final_stats |= fin;
        }) {}
        if let Some(p) = playout.as_mut() {
            p.pop(now, |bytes| {
                republish(bytes, &mut outs);
            });
        }
        if let Some(Liveness::Silent { last_ns }) = stats.poll(now, silence_ns) {
            tracing::warn!(
                "link silent: no frame from the {} for {:.0} ms",
                side.peer().as_str(),
                now.saturating_sub(last_ns) as f64 * 1e-6
            );
        }
        if now >= next_write {
            write_network(
                &out_file,
                side,
                &stats,
                playout.as_ref().map_or(0, |p| p.skipped),
                &line,
                &impairment,
            );
            next_write = now + 1_000_000_000;
        }
    }
    if end {
        tracing::info!("the plant's last state has passed: the session ends");
    }
    drop(subs);
    write_network(
        &out_file,
        side,
        &stats,
        playout.as_ref().map_or(0, |p| p.skipped),
        &line,
        &impairment,
    );
    if let Some(f) = &out_file {
        tracing::info!("link statistics in {}", f.display());
    }
    Ok(())
}

/// Decodes and counts one frame as it arrives: its kind if it is to be passed on (not
/// refused, not overtaken).
fn account(
    bytes: &[u8],
    now: u64,
    stats: &mut LinkStats,
    shared: &Shared,
    heard: &mut bool,
) -> Option<Kind> {
    let f = match decode(bytes) {
        Ok(f) => f,
        Err(e) => {
            stats.on_refused();
            if stats.refused <= 5 {
                tracing::warn!("frame refused: {e}");
            }
            return None;
        }
    };
    let (verdict, back) = stats.on_frame(f.kind, &f.link, now);
    if let Some(Liveness::Back { silent_ms }) = back {
        tracing::info!("link back after {silent_ms:.0} ms of silence");
    }
    if !*heard {
        *heard = true;
        tracing::info!("first frame from the other side");
    }
    if verdict == Verdict::Overtaken {
        return None;
    }
    shared.echo_ns.store(f.link.sent_ns, Ordering::Release);
    shared.echo_at_ns.store(now, Ordering::Release);
    Some(f.kind)
}

/// Republishes a frame [`account`] passed: whether it was the plant's last state, and
/// whether it was the haptic process's last statistics.
fn republish(bytes: &[u8], outs: &mut Outs) -> (bool, bool) {
    let Ok(f) = decode(bytes) else {
        return (false, false);
    };
    let header = f.header;
    let r = match (outs, f.kind) {
        (Outs::Station { state }, Kind::State) => f
            .sample::<PlantState>()
            .map(|st| state.publish(header, |s| *s = st)),
        (Outs::Vehicle { command, .. }, Kind::Command) => f
            .sample::<HapticCommand>()
            .map(|c| command.publish(header, |s| *s = c)),
        (Outs::Vehicle { stats: out, .. }, Kind::Stats) => f
            .sample::<CycleStats>()
            .map(|c| out.publish(header, |s| *s = c)),
        _ => None,
    };
    if let Some(Err(e)) = r {
        tracing::warn!("republish: {e}");
    }
    let final_stats =
        f.kind == Kind::Stats && f.sample::<CycleStats>().is_some_and(|c| c.final_ != 0);
    (
        f.kind == Kind::State && f.header.flags & FLAG_END != 0,
        final_stats,
    )
}

/// This side's view of the link, to `OUT/network-<role>.json` (write, then rename: a reader
/// never sees half a file).
fn write_network(
    path: &Option<PathBuf>,
    side: Side,
    stats: &LinkStats,
    playout_skipped: u64,
    line: &DelayLine,
    injected: &Impairment,
) {
    let Some(path) = path else { return };
    let mut v = stats.json();
    v["role"] = side.as_str().into();
    v["injected"] = serde_json::json!({
        "delay_ms": injected.delay_ms,
        "jitter_ms": injected.jitter_ms,
        "loss": injected.loss,
    });
    v["silence_limit_ms"] = SILENCE_MS.into();
    v["injected_lost"] = line.dropped_injected.into();
    v["delay_line_full"] = line.dropped_full.into();
    v["playout_skipped"] = playout_skipped.into();
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(&v).unwrap_or_default();
    if std::fs::write(&tmp, text).is_ok() {
        let _ = std::fs::rename(&tmp, path);
    }
}
