//! The monitor's I/O edge: writes the session recording (see [`acts_recording::schema`]) and serves
//! the live view, both through the Foxglove SDK (one `log` feeds the MCAP file and the
//! WebSocket clients).
//!
//! Crash safety: chunks are built in memory (MCAP writer without seeking) and written whole,
//! at most 1 MiB of samples (~0.1 s at 1 kHz) or [`FLUSH_INTERVAL`] apart, straight to the
//! file (no user-space buffer). A monitor killed with SIGKILL leaves every chunk written
//! before: the file reads up to its last complete chunk.

use crate::MonitorError;
use crate::scene::SceneBuilder;
use acts_config::Config;
use acts_recording::codec::{self, Cdr, FloorSample, Writer};
use acts_recording::{self as recording, Stamp, Tally, topic};
use acts_shm_types::{Actuation, CycleStats, HapticCommand, Header, PlantState, Reference};
use foxglove::messages::SceneUpdate;
use foxglove::{
    Channel, Context, McapCompression, McapWriteOptions, McapWriterHandle, PartialMetadata,
    RawChannel, Schema, WebSocketServerHandle,
};
use mcap::write::NoSeek;
use serde_json::{Value, json};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Uncompressed size at which a chunk is closed and written.
pub const CHUNK_BYTES: u64 = 1 << 20;
/// A chunk is also written when it is this old (wall clock).
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(500);

pub struct Options {
    /// Where to write the recording; None: no recording.
    pub path: Option<PathBuf>,
    /// Live view port on 127.0.0.1; None: off.
    pub live_port: Option<u16>,
    pub scene_hz: f64,
    pub dt: f64,
    /// Unix time of tick 0 (ns): the base of the messages' log time.
    pub t0_unix_ns: u64,
}

struct Channels {
    command: Arc<RawChannel>,
    reference: Arc<RawChannel>,
    actuation: Arc<RawChannel>,
    state: Arc<RawChannel>,
    floor: Arc<RawChannel>,
    stats: BTreeMap<String, Arc<RawChannel>>,
    scene: Channel<SceneUpdate>,
}

pub struct Recorder {
    ctx: Arc<Context>,
    mcap: Option<McapWriterHandle<NoSeek<File>>>,
    file_name: String,
    live: Option<WebSocketServerHandle>,
    ch: Channels,
    buf: Writer,
    scene: SceneBuilder,
    reference: Option<Reference>,
    scene_every: u64,
    next_scene_tick: u64,
    t0: u64,
    dt_ns: u64,
    now_log: u64,
    last_flush: Instant,
    pub tally: Tally,
    error: Option<String>,
}

fn sample_channel<T: Cdr>(ctx: &Arc<Context>, t: &str) -> Result<Arc<RawChannel>, MonitorError> {
    ctx.channel_builder(t)
        .message_encoding("cdr")
        .schema(Schema::new(
            codec::sample_schema_name::<T>(),
            "ros2msg",
            codec::sample_schema::<T>().into_bytes(),
        ))
        .build_raw()
        .map_err(|e| MonitorError::recording(format!("channel {t}"), e))
}

impl Recorder {
    /// Opens the recording (writing `meta` and the config first) and the live view.
    pub fn start(
        opts: Options,
        cfg: &Config,
        processes: &[&str],
        meta: &BTreeMap<String, String>,
    ) -> Result<Self, MonitorError> {
        let ctx = Context::new();
        let (floor_name, floor_schema) = codec::message_schema::<FloorSample>();
        let mut stats = BTreeMap::new();
        for p in processes {
            stats.insert(
                p.to_string(),
                sample_channel::<CycleStats>(&ctx, &topic::stats(p))?,
            );
        }
        let ch = Channels {
            command: sample_channel::<HapticCommand>(&ctx, topic::HAPTIC_COMMAND)?,
            reference: sample_channel::<Reference>(&ctx, topic::REFERENCE)?,
            actuation: sample_channel::<Actuation>(&ctx, topic::ACTUATION)?,
            state: sample_channel::<PlantState>(&ctx, topic::PLANT_STATE)?,
            floor: ctx
                .channel_builder(topic::MACHINE_FLOOR)
                .message_encoding("cdr")
                .schema(Schema::new(
                    floor_name,
                    "ros2msg",
                    floor_schema.into_bytes(),
                ))
                .build_raw()
                .map_err(|e| {
                    MonitorError::recording(format!("channel {}", topic::MACHINE_FLOOR), e)
                })?,
            stats,
            scene: ctx.channel_builder(topic::SCENE).build::<SceneUpdate>(),
        };
        let mut file_name = String::new();
        let mcap = match &opts.path {
            None => None,
            Some(path) => {
                file_name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                Some(Self::open(&ctx, path, cfg, meta, opts.t0_unix_ns)?)
            }
        };
        let live = match opts.live_port {
            None => None,
            Some(port) => Some(
                ctx.websocket_server()
                    .name("acts")
                    .bind("127.0.0.1", port)
                    .start_blocking()
                    .map_err(|e| {
                        MonitorError::recording(format!("live view on 127.0.0.1:{port}"), e)
                    })?,
            ),
        };
        let dt_ns = (opts.dt * 1e9).round().max(1.0) as u64;
        Ok(Self {
            ctx,
            mcap,
            file_name,
            live,
            ch,
            buf: Writer::new(),
            scene: SceneBuilder::new(cfg),
            reference: None,
            scene_every: ((1.0 / (opts.scene_hz * opts.dt)).round() as u64).max(1),
            next_scene_tick: 0,
            t0: opts.t0_unix_ns,
            dt_ns,
            now_log: opts.t0_unix_ns,
            last_flush: Instant::now(),
            tally: Tally::default(),
            error: None,
        })
    }

    fn open(
        ctx: &Arc<Context>,
        path: &Path,
        cfg: &Config,
        meta: &BTreeMap<String, String>,
        t0: u64,
    ) -> Result<McapWriterHandle<NoSeek<File>>, MonitorError> {
        let file = File::create(path)
            .map_err(|e| MonitorError::io(format!("recording {}", path.display()), e))?;
        // zstd at its fastest level (2 % more bytes than the default level on these samples),
        // in this thread: no worker threads competing with the real-time processes.
        let opts = McapWriteOptions::new()
            .compression(Some(McapCompression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .chunk_size(Some(CHUNK_BYTES))
            .disable_seeking(true)
            .profile("");
        let h = ctx
            .mcap_writer_with_options(opts)
            .create(NoSeek::new(file))
            .map_err(|e| MonitorError::recording(format!("recording {}", path.display()), e))?;
        h.write_metadata(recording::META_SESSION, meta.clone())
            .map_err(|e| MonitorError::recording("recording metadata", e))?;
        let text =
            toml::to_string(cfg).map_err(|e| MonitorError::recording("config as TOML", e))?;
        h.attach(&foxglove::McapAttachment {
            log_time: t0,
            create_time: t0,
            name: recording::CONFIG_ATTACHMENT.into(),
            media_type: "application/toml".into(),
            data: Cow::Owned(text.into_bytes()),
        })
        .map_err(|e| MonitorError::recording("recording config attachment", e))?;
        h.flush()
            .map_err(|e| MonitorError::recording("recording flush", e))?;
        Ok(h)
    }

    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(|l| l.port())
    }

    fn log_time(&self, tick: u64) -> u64 {
        self.t0 + tick * self.dt_ns
    }

    fn sample<T: Cdr>(&mut self, ch: &Arc<RawChannel>, h: &Header, data: &T, log_time: u64) {
        if !ch.has_sinks() {
            return;
        }
        codec::encode_sample(&mut self.buf, h, data);
        ch.log_with_meta(self.buf.bytes(), PartialMetadata::with_log_time(log_time));
        if self.mcap.is_some() {
            self.tally.see(ch.topic(), Some(Stamp::of(h)));
        }
    }

    /// A plant state; also the scene when one is due.
    pub fn state(&mut self, h: &Header, s: &PlantState) {
        self.now_log = self.log_time(h.tick);
        let ch = self.ch.state.clone();
        self.sample(&ch, h, s, self.now_log);
        if h.tick >= self.next_scene_tick && self.ch.scene.has_sinks() {
            self.next_scene_tick = h.tick + self.scene_every;
            let u = self.scene.update(s, self.reference.as_ref(), self.now_log);
            self.ch
                .scene
                .log_with_meta(&u, PartialMetadata::with_log_time(self.now_log));
            if self.mcap.is_some() {
                self.tally.see(topic::SCENE, None);
            }
        }
    }

    pub fn reference(&mut self, h: &Header, r: &Reference) {
        let ch = self.ch.reference.clone();
        self.sample(&ch, h, r, self.log_time(h.tick));
        self.reference = Some(*r);
    }

    pub fn command(&mut self, h: &Header, c: &HapticCommand) {
        let ch = self.ch.command.clone();
        self.sample(&ch, h, c, self.log_time(h.tick));
    }

    pub fn actuation(&mut self, h: &Header, a: &Actuation) {
        let ch = self.ch.actuation.clone();
        self.sample(&ch, h, a, self.log_time(h.tick));
    }

    pub fn stats(&mut self, process: &str, h: &Header, s: &CycleStats) {
        if let Some(ch) = self.ch.stats.get(process).cloned() {
            self.sample(&ch, h, s, self.now_log);
        }
    }

    pub fn floor(&mut self, f: &FloorSample) {
        let ch = &self.ch.floor;
        if !ch.has_sinks() {
            return;
        }
        codec::encode(&mut self.buf, f);
        ch.log_with_meta(
            self.buf.bytes(),
            PartialMetadata::with_log_time(self.now_log),
        );
        if self.mcap.is_some() {
            self.tally.see(
                topic::MACHINE_FLOOR,
                Some(Stamp {
                    seq: f.seq,
                    tick: 0,
                    publish_ns: f.release_ns + f.lateness_ns,
                }),
            );
        }
    }

    /// Writes the open chunk when it is [`FLUSH_INTERVAL`] old; a write error stops the
    /// recording (the report says so).
    pub fn flush_if_due(&mut self) {
        if self.last_flush.elapsed() < FLUSH_INTERVAL {
            return;
        }
        self.last_flush = Instant::now();
        if let Some(m) = &self.mcap
            && let Err(e) = m.flush()
        {
            tracing::error!("recording stopped: {e}");
            self.error = Some(e.to_string());
            self.mcap = None;
        }
    }

    /// Writes `acts.end` and closes the file (summary and footer). Returns the report's
    /// `recording` object.
    pub fn finish(mut self, end: BTreeMap<String, String>) -> Value {
        let enabled = self.mcap.is_some() || self.error.is_some();
        let mut complete = false;
        if let Some(m) = self.mcap.take() {
            let r = m
                .write_metadata(recording::META_END, end)
                .and_then(|_| m.close().map(|_| ()));
            match r {
                Ok(()) => complete = self.error.is_none(),
                Err(e) => {
                    tracing::error!("closing the recording: {e}");
                    self.error = Some(e.to_string());
                }
            }
        }
        if let Some(l) = self.live.take() {
            let _ = l.stop();
        }
        drop(self.ctx);
        if !enabled {
            return json!({ "enabled": false });
        }
        recording::summary_json(
            &self.file_name,
            complete,
            &self.tally,
            self.error.as_deref(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_recording::Item;

    fn record(dir: &Path, ticks: u64, close: bool) -> (PathBuf, Tally) {
        let cfg = Config::default();
        let path = dir.join(recording::FILE_NAME);
        let meta = BTreeMap::from([("scenario".to_string(), "hover".to_string())]);
        let mut r = Recorder::start(
            Options {
                path: Some(path.clone()),
                live_port: None,
                scene_hz: 100.0,
                dt: cfg.plant.dt,
                t0_unix_ns: 1_000_000_000,
            },
            &cfg,
            &["plant"],
            &meta,
        )
        .unwrap();
        for k in 0..ticks {
            let h = Header {
                seq: k,
                tick: k,
                publish_ns: 5_000 + k * 1_000_000,
                ..Default::default()
            };
            let mut s = PlantState {
                count: 8,
                time_s: k as f64 * cfg.plant.dt,
                ..Default::default()
            };
            s.truth.payload_orientation = [1.0, 0.0, 0.0, 0.0];
            s.truth.payload_position = [0.0, 0.0, 4.0 + k as f64 * 1e-6];
            r.state(&h, &s);
            r.reference(&h, &Reference::default());
            r.floor(&FloorSample {
                seq: k,
                release_ns: k * 1_000_000,
                lateness_ns: 60_000,
            });
        }
        r.stats("plant", &Header::default(), &CycleStats::default());
        let tally = r.tally.clone();
        if close {
            let j = r.finish(BTreeMap::from([("ended".into(), "completed".into())]));
            assert_eq!(j["complete"], true);
        } else {
            // Written chunks only, as after a SIGKILL (the writer is leaked, never closed).
            r.last_flush = Instant::now() - FLUSH_INTERVAL;
            r.flush_if_due();
            std::mem::forget(r);
        }
        (path, tally)
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("acts-recorder-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_closed_recording_reads_back_every_message_with_its_config() {
        let d = tmp("closed");
        let (path, tally) = record(&d, 2000, true);
        let bytes = std::fs::read(&path).unwrap();
        let mut states = 0;
        let mut last_z = 0.0;
        let c = recording::read(&bytes, |item| {
            if let Item::State(h, s) = item {
                assert_eq!(h.seq, states);
                states += 1;
                last_z = s.truth.payload_position[2];
            }
        });
        assert!(c.complete(), "{:?}", c.error);
        assert_eq!(states, 2000);
        assert_eq!(last_z, 4.0 + 1999.0 * 1e-6);
        assert_eq!(c.tally, tally);
        // A 100 Hz scene over 2 s of ticks (1 ms each).
        assert_eq!(c.tally.0[topic::SCENE].messages, 200);
        let cfg = Config::parse(&c.config_text().unwrap()).unwrap();
        assert_eq!(cfg, Config::default());
        assert_eq!(c.metadata[recording::META_SESSION]["scenario"], "hover");
        assert_eq!(c.metadata[recording::META_END]["ended"], "completed");
        assert_eq!(
            c.channels[topic::PLANT_STATE],
            "acts_msgs/msg/PlantStateSample"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_recording_cut_anywhere_reads_up_to_its_last_complete_chunk() {
        let d = tmp("cut");
        // ~5 MiB of samples: several chunks written, the last one still in memory.
        let (path, tally) = record(&d, 1200, false);
        let bytes = std::fs::read(&path).unwrap();
        let c = recording::read(&bytes, |_| {});
        assert!(!c.complete());
        let got = c.tally.0.get(topic::PLANT_STATE).map_or(0, |t| t.messages);
        assert!(
            got > 0 && got <= tally.0[topic::PLANT_STATE].messages,
            "{got}"
        );
        assert!(recording::head(&bytes).config_text().is_some());
        // Cut mid-record at many offsets: never a panic, never more messages than before.
        let mut prev = 0;
        for k in 1..40 {
            let cut = &bytes[..bytes.len() * k / 40];
            let n = recording::read(cut, |_| {}).tally.messages();
            assert!(n >= prev, "cut {k}: {n} < {prev}");
            prev = n;
        }
        std::fs::remove_dir_all(&d).unwrap();
    }
}
