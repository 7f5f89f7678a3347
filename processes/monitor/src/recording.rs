//! The session recording: `DIR/session.mcap`, its topics and a reader.
//!
//! Contents (all written by the monitor, none by a real-time process):
//! - one channel per service, every sample with its [`Header`] (`cdr`, `ros2msg` schemas from
//!   [`crate::codec`]): `/acts/haptic_command`, `/acts/reference`, `/acts/actuation`,
//!   `/acts/plant_state`, `/acts/stats/<process>`;
//! - `/acts/machine_floor`: every wake-up of the monitor's bare 1 kHz timer;
//! - `/scene`: `foxglove.SceneUpdate` at `monitor.scene_hz` per simulated second;
//! - attachment `config.toml`: the effective config (`toml::to_string` of it, so its
//!   `Config::hash_hex` is the session's `config_hash`);
//! - metadata `acts.session` (written first: scenario, mode, seed, git revision, machine, ...,
//!   and `meta_json`, the report's `meta` object) and `acts.end` (written last: how the session
//!   ended). A file without `acts.end` was cut short (monitor killed): it reads up to its last
//!   complete chunk.
//!
//! Message log time: `recording_start_unix_ns + tick * dt` for tick-stamped samples (simulated
//! time, so Foxglove plays a lockstep session at its simulated speed); the statistics, the
//! machine floor and the scene take the log time of the latest plant state. The measured
//! stamps (CLOCK_MONOTONIC) stay in each message's header.

use crate::codec::{self, FloorSample};
use acts_shm_types::{Actuation, CycleStats, HapticCommand, Header, PlantState, Reference};
use serde_json::{Value, json};
use std::collections::BTreeMap;

pub const FILE_NAME: &str = "session.mcap";
pub const CONFIG_ATTACHMENT: &str = "config.toml";
pub const META_SESSION: &str = "acts.session";
pub const META_END: &str = "acts.end";
/// Version of the layout above, in `acts.session` as `format`.
pub const FORMAT: &str = "1";

pub mod topic {
    pub const HAPTIC_COMMAND: &str = "/acts/haptic_command";
    pub const REFERENCE: &str = "/acts/reference";
    pub const ACTUATION: &str = "/acts/actuation";
    pub const PLANT_STATE: &str = "/acts/plant_state";
    pub const STATS_PREFIX: &str = "/acts/stats/";
    pub const MACHINE_FLOOR: &str = "/acts/machine_floor";
    pub const SCENE: &str = "/scene";

    pub fn stats(process: &str) -> String {
        format!("{STATS_PREFIX}{process}")
    }
}

/// Stamps of one recorded message.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stamp {
    pub seq: u64,
    pub tick: u64,
    pub publish_ns: u64,
}

impl Stamp {
    pub fn of(h: &Header) -> Self {
        Self {
            seq: h.seq,
            tick: h.tick,
            publish_ns: h.publish_ns,
        }
    }
}

/// Messages per channel and the stamps of the first and the last.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChannelTally {
    pub messages: u64,
    pub first: Option<Stamp>,
    pub last: Option<Stamp>,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally(pub BTreeMap<String, ChannelTally>);

impl Tally {
    pub fn see(&mut self, topic: &str, stamp: Option<Stamp>) {
        let c = self.0.entry(topic.to_string()).or_default();
        c.messages += 1;
        if let Some(s) = stamp {
            c.first.get_or_insert(s);
            c.last = Some(s);
        }
    }

    pub fn messages(&self) -> u64 {
        self.0.values().map(|c| c.messages).sum()
    }

    /// The report's `recording.channels`.
    pub fn to_json(&self) -> Value {
        let st = |s: &Option<Stamp>| {
            s.map_or(
                Value::Null,
                |s| json!({ "seq": s.seq, "tick": s.tick, "publish_ns": s.publish_ns }),
            )
        };
        let m: serde_json::Map<String, Value> = self
            .0
            .iter()
            .map(|(k, c)| {
                (
                    k.clone(),
                    json!({ "messages": c.messages, "first": st(&c.first), "last": st(&c.last) }),
                )
            })
            .collect();
        Value::Object(m)
    }
}

/// One decoded message of a recording.
pub enum Item<'a> {
    Command(&'a Header, &'a HapticCommand),
    Reference(&'a Header, &'a Reference),
    Actuation(&'a Header, &'a Actuation),
    State(&'a Header, &'a PlantState),
    Stats(&'a str, &'a Header, &'a CycleStats),
    Floor(&'a FloorSample),
}

/// Everything but the messages, plus how the read went.
#[derive(Debug, Default)]
pub struct Contents {
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: BTreeMap<String, Vec<u8>>,
    pub tally: Tally,
    /// Topics seen with their schema names.
    pub channels: BTreeMap<String, String>,
    /// Why reading stopped before the end of the file (truncated tail, bad record).
    pub error: Option<String>,
}

impl Contents {
    pub fn config_text(&self) -> Option<String> {
        self.attachments
            .get(CONFIG_ATTACHMENT)
            .map(|b| String::from_utf8_lossy(b).into_owned())
    }

    /// Whether the monitor closed the recording (its last metadata record is there).
    pub fn complete(&self) -> bool {
        self.metadata.contains_key(META_END) && self.error.is_none()
    }
}

/// The report's `recording` object.
pub fn summary_json(file: &str, complete: bool, tally: &Tally, error: Option<&str>) -> Value {
    json!({
        "enabled": true,
        "file": file,
        "complete": complete,
        "messages": tally.messages(),
        "channels": tally.to_json(),
        "error": error,
    })
}

impl Contents {
    /// The report's `recording` object for this recording, read from `file`.
    pub fn summary_json(&self, file: &str) -> Value {
        summary_json(file, self.complete(), &self.tally, self.error.as_deref())
    }
}

fn stamp_of(item: &Item) -> Option<Stamp> {
    match item {
        Item::Command(h, _)
        | Item::Reference(h, _)
        | Item::Actuation(h, _)
        | Item::State(h, _)
        | Item::Stats(_, h, _) => Some(Stamp::of(h)),
        Item::Floor(f) => Some(Stamp {
            seq: f.seq,
            tick: 0,
            publish_ns: f.release_ns + f.lateness_ns,
        }),
    }
}

/// Metadata and attachments only (they sit outside the chunks): a quick scan that does not
/// decompress any message.
pub fn head(bytes: &[u8]) -> Contents {
    use mcap::records::Record;
    let mut out = Contents::default();
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let reader = match mcap::read::LinearReader::new_with_options(bytes, opts) {
        Ok(r) => r,
        Err(e) => {
            out.error = Some(format!("not an MCAP file: {e}"));
            return out;
        }
    };
    for rec in reader {
        match rec {
            Ok(Record::Metadata(m)) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Ok(Record::Attachment { header, data, .. }) => {
                out.attachments.insert(header.name, data.into_owned());
            }
            Ok(Record::DataEnd(_)) => break,
            Ok(_) => {}
            Err(e) => {
                out.error = Some(e.to_string());
                break;
            }
        }
    }
    out
}

/// Reads a recording from start to end in file order (the monitor's order), calling `on` for
/// every acts sample. Tolerates a file cut short: reading stops at the first bad or truncated
/// record and [`Contents::error`] says why. Scene messages are counted, not decoded.
pub fn read(bytes: &[u8], mut on: impl FnMut(Item)) -> Contents {
    use mcap::records::Record;
    let mut out = Contents::default();
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let reader = match mcap::read::ChunkFlattener::new_with_options(bytes, opts) {
        Ok(r) => r,
        Err(e) => {
            out.error = Some(format!("not an MCAP file: {e}"));
            return out;
        }
    };
    let mut schemas: BTreeMap<u16, (String, Vec<u8>)> = BTreeMap::new();
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    for rec in reader {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                out.error = Some(format!(
                    "reading stopped after {} messages: {e}",
                    out.tally.messages()
                ));
                break;
            }
        };
        match rec {
            Record::Schema { header, data } => {
                schemas.insert(header.id, (header.name.clone(), data.into_owned()));
            }
            Record::Channel(c) => {
                let (name, text) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                // The sample layout is the schema: another layout cannot be decoded.
                if let Some(want) = expected_schema(&c.topic)
                    && want.as_bytes() != text.as_slice()
                {
                    out.error = Some(format!(
                        "{}: recorded with another sample layout ({name}) than this acts \
                         version's; read it with the acts revision that recorded it (its \
                         `acts.session` metadata, key `git_revision`)",
                        c.topic
                    ));
                    break;
                }
                out.channels.insert(c.topic.clone(), name);
                topics.insert(c.id, c.topic);
            }
            Record::Metadata(m) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Record::Attachment { header, data, .. } => {
                out.attachments.insert(header.name, data.into_owned());
            }
            Record::Message { header, data } => {
                let Some(t) = topics.get(&header.channel_id) else {
                    out.error = Some(format!("message on unknown channel {}", header.channel_id));
                    break;
                };
                if let Err(e) = dispatch(t, &data, &mut |item| {
                    out.tally.see(t, stamp_of(&item));
                    on(item)
                }) {
                    out.error = Some(format!("{t}: {e}"));
                    break;
                }
                if t.as_str() == topic::SCENE {
                    out.tally.see(t, None);
                }
            }
            Record::DataEnd(_) => break,
            _ => {}
        }
    }
    out
}

/// The schema text this version records on a sample topic (None: not a decoded topic).
fn expected_schema(t: &str) -> Option<String> {
    Some(match t {
        topic::HAPTIC_COMMAND => codec::sample_schema::<HapticCommand>(),
        topic::REFERENCE => codec::sample_schema::<Reference>(),
        topic::ACTUATION => codec::sample_schema::<Actuation>(),
        topic::PLANT_STATE => codec::sample_schema::<PlantState>(),
        _ => return None,
    })
}

fn dispatch(t: &str, data: &[u8], on: &mut dyn FnMut(Item)) -> Result<(), codec::DecodeError> {
    match t {
        topic::HAPTIC_COMMAND => {
            let (h, c) = codec::decode_sample::<HapticCommand>(data)?;
            on(Item::Command(&h, &c));
        }
        topic::REFERENCE => {
            let (h, r) = codec::decode_sample::<Reference>(data)?;
            on(Item::Reference(&h, &r));
        }
        topic::ACTUATION => {
            let (h, a) = codec::decode_sample::<Actuation>(data)?;
            on(Item::Actuation(&h, &a));
        }
        topic::PLANT_STATE => {
            let (h, s) = codec::decode_sample::<PlantState>(data)?;
            on(Item::State(&h, &s));
        }
        topic::MACHINE_FLOOR => {
            let f = codec::decode::<FloorSample>(data)?;
            on(Item::Floor(&f));
        }
        _ => {
            if let Some(p) = t.strip_prefix(topic::STATS_PREFIX) {
                let (h, s) = codec::decode_sample::<CycleStats>(data)?;
                on(Item::Stats(p, &h, &s));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// An MCAP file with one plant-state channel of `schema` text holding one sample.
    fn recording_with(schema: &str) -> Vec<u8> {
        let mut bytes = Vec::new();
        {
            let mut w = mcap::Writer::new(std::io::Cursor::new(&mut bytes)).unwrap();
            let sid = w
                .add_schema(
                    &codec::sample_schema_name::<PlantState>(),
                    "ros2msg",
                    schema.as_bytes(),
                )
                .unwrap();
            let cid = w
                .add_channel(sid, topic::PLANT_STATE, "cdr", &BTreeMap::new())
                .unwrap();
            let s = PlantState {
                count: 8,
                time_s: 0.5,
                ..Default::default()
            };
            let mut buf = codec::Writer::new();
            codec::encode_sample(&mut buf, &Header::default(), &s);
            let h = mcap::records::MessageHeader {
                channel_id: cid,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            };
            w.write_to_known_channel(&h, buf.bytes()).unwrap();
            w.finish().unwrap();
        }
        bytes
    }

    #[test]
    fn a_recording_of_this_layout_decodes() {
        let file = recording_with(&codec::sample_schema::<PlantState>());
        let mut times = Vec::new();
        let c = read(&file, |it| {
            if let Item::State(_, s) = it {
                times.push(s.time_s);
            }
        });
        assert_eq!(c.error, None);
        assert_eq!(times, vec![0.5]);
    }

    #[test]
    fn a_recording_of_another_layout_is_refused_with_the_reason() {
        // As a recording made before PlantState grew a field would look.
        let old = codec::sample_schema::<PlantState>().replace("float64[16] clearance_uav\n", "");
        let mut seen = 0;
        let c = read(&recording_with(&old), |_| seen += 1);
        assert_eq!(seen, 0);
        let e = c.error.expect("an error");
        assert!(e.contains("another sample layout"), "{e}");
        assert!(e.starts_with(topic::PLANT_STATE), "{e}");
    }
}
