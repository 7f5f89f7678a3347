//! Reads a recording (layout in [`crate::schema`]) with the `mcap` crate and decodes every acts
//! sample with [`crate::codec`].
//!
//! Reading never panics on a bad file: it stops at the first record it cannot read or decode
//! and says why in [`Contents::error`], keeping everything read before (a file cut short by a
//! killed monitor reads up to its last complete chunk).

use crate::codec::{self, FloorSample};
use crate::schema::{CONFIG_ATTACHMENT, META_END, expected_schema, topic};
use crate::tally::{Stamp, Tally, summary_json};
use acts_shm_types::{Actuation, CycleStats, HapticCommand, Header, PlantState, Reference};
use serde_json::Value;
use std::collections::BTreeMap;

/// Why reading stopped before the end of a recording.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("not an MCAP file: {0}")]
    NotMcap(#[source] mcap::McapError),
    /// A bad or truncated record before the data end (by [`head`]).
    #[error("reading the metadata stopped: {0}")]
    Head(#[source] mcap::McapError),
    /// A bad or truncated record (a file cut short ends with one).
    #[error("reading stopped after {messages} messages: {source}")]
    Record {
        messages: u64,
        #[source]
        source: mcap::McapError,
    },
    #[error(
        "{topic}: recorded with another sample layout ({schema}) than this acts version's; read \
         it with the acts revision that recorded it (its `acts.session` metadata, key \
         `git_revision`)"
    )]
    Layout { topic: String, schema: String },
    #[error("message on unknown channel {0}")]
    UnknownChannel(u16),
    #[error("{topic}: {source}")]
    Decode {
        topic: String,
        #[source]
        source: codec::DecodeError,
    },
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
    pub error: Option<ReadError>,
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

impl Contents {
    /// The report's `recording` object for this recording, read from `file`.
    pub fn summary_json(&self, file: &str) -> Value {
        let error = self.error.as_ref().map(ToString::to_string);
        summary_json(file, self.complete(), &self.tally, error.as_deref())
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
            out.error = Some(ReadError::NotMcap(e));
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
                out.error = Some(ReadError::Head(e));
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
            out.error = Some(ReadError::NotMcap(e));
            return out;
        }
    };
    let mut schemas: BTreeMap<u16, (String, Vec<u8>)> = BTreeMap::new();
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    for rec in reader {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                out.error = Some(ReadError::Record {
                    messages: out.tally.messages(),
                    source: e,
                });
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
                    out.error = Some(ReadError::Layout {
                        topic: c.topic.to_string(),
                        schema: name,
                    });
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
                    out.error = Some(ReadError::UnknownChannel(header.channel_id));
                    break;
                };
                if let Err(e) = dispatch(t, &data, &mut |item| {
                    out.tally.see(t, stamp_of(&item));
                    on(item)
                }) {
                    out.error = Some(ReadError::Decode {
                        topic: t.clone(),
                        source: e,
                    });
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
        assert!(c.error.is_none(), "{:?}", c.error);
        assert_eq!(times, vec![0.5]);
    }

    #[test]
    fn a_recording_of_another_layout_is_refused_with_the_reason() {
        // As a recording made before PlantState grew a field would look.
        let old = codec::sample_schema::<PlantState>().replace("float64[16] clearance_uav\n", "");
        let mut seen = 0;
        let c = read(&recording_with(&old), |_| seen += 1);
        assert_eq!(seen, 0);
        let e = c.error.expect("an error").to_string();
        assert!(e.contains("another sample layout"), "{e}");
        assert!(e.starts_with(topic::PLANT_STATE), "{e}");
    }
}
