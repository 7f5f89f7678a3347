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
use mcap::records::Record;
use serde_json::Value;
use std::collections::BTreeMap;

/// Why reading stopped before the end of a recording.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("not an MCAP file: {0}")]
    NotMcap(#[source] mcap::McapError),
    #[error("not an MCAP file: no record (empty, or cut before its first record)")]
    Empty,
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
            publish_ns: f.release_ns.saturating_add(f.lateness_ns),
        }),
    }
}

/// Metadata and attachments only (they sit outside the chunks): a quick scan that does not
/// decompress any message.
pub fn head(bytes: &[u8]) -> Contents {
    let mut out = Contents::default();
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let reader = match mcap::read::LinearReader::new_with_options(bytes, opts) {
        Ok(r) => r,
        Err(e) => {
            out.error = Some(ReadError::NotMcap(e));
            return out;
        }
    };
    let mut seen = false;
    for rec in reader {
        let seen_before = std::mem::replace(&mut seen, true);
        match rec {
            Ok(Record::Metadata(m)) => {
                out.metadata.insert(m.name, m.metadata);
            }
            Ok(Record::Attachment { header, data, .. }) => {
                out.attachments.insert(header.name, data.into_owned());
            }
            Ok(Record::DataEnd(_)) => break,
            Ok(_) => {}
            Err(e) if !seen_before => {
                out.error = Some(ReadError::NotMcap(e));
                break;
            }
            Err(e) => {
                out.error = Some(ReadError::Head(e));
                break;
            }
        }
    }
    if !seen && out.error.is_none() {
        out.error = Some(ReadError::Empty);
    }
    out
}

/// Reads a recording from start to end in file order (the monitor's order), calling `on` for
/// every acts sample. Tolerates a file cut short: reading stops at the first bad or truncated
/// record and [`Contents::error`] says why. Scene messages are counted, not decoded.
pub fn read(bytes: &[u8], mut on: impl FnMut(Item)) -> Contents {
    let mut out = Contents::default();
    let mut schemas: BTreeMap<u16, (String, Vec<u8>)> = BTreeMap::new();
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut seen = 0usize;
    for (k, rec) in records(bytes).enumerate() {
        seen = k + 1;
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                out.error = Some(if k == 0 {
                    ReadError::NotMcap(e)
                } else {
                    ReadError::Record {
                        messages: out.tally.messages(),
                        source: e,
                    }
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
    if seen == 0 && out.error.is_none() {
        out.error = Some(ReadError::Empty);
    }
    out
}

/// Largest record [`read`] loads, after decompression. No record acts writes comes near (a
/// sample is a few KiB, a chunk 1 MiB); a corrupt length field beyond it is an error, not an
/// allocation of that size.
pub const MAX_RECORD_BYTES: usize = 64 << 20;

/// The records of an MCAP file in file order, chunks unpacked (no end magic needed). Each
/// complete chunk is decompressed whole and its CRC checked before any of its records is
/// parsed: a damaged chunk is an error, not garbage. A file cut short (a killed monitor) ends
/// in a chunk that was being written: the records of its written part are read as well, as
/// far as they decompress and parse, then the truncation is the error. What a crash cut off
/// that chunk is thus not lost with it.
fn records(bytes: &[u8]) -> impl Iterator<Item = mcap::McapResult<Record<'static>>> + '_ {
    let mut strict = Some(chunk_records(bytes, true));
    let mut read = 0usize;
    let mut salvage = None;
    std::iter::from_fn(move || {
        if let Some(s) = strict.as_mut() {
            match s.next() {
                Some(Err(mcap::McapError::UnexpectedEof)) => {
                    // The same records again without the whole-chunk check, past those read.
                    strict = None;
                    salvage = Some(chunk_records(bytes, false).skip(read));
                }
                Some(r) => {
                    read += 1;
                    return Some(r);
                }
                None => return None,
            }
        }
        salvage.as_mut()?.next()
    })
}

/// The records of an MCAP file, chunks unpacked; `whole_chunks`: each chunk is checked (CRC)
/// and parsed only once all of it is read.
fn chunk_records(
    bytes: &[u8],
    whole_chunks: bool,
) -> impl Iterator<Item = mcap::McapResult<Record<'static>>> + '_ {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut rest = bytes;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_record_length_limit(MAX_RECORD_BYTES)
            .with_prevalidate_chunk_crcs(whole_chunks)
            .with_validate_chunk_crcs(true),
    );
    std::iter::from_fn(move || {
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    // 0 bytes at the end of the file: the reader sees the end.
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::parse_record(opcode, data).map(Record::into_owned));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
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
        let s = PlantState {
            count: 8,
            time_s: 0.5,
            ..Default::default()
        };
        recording_of(schema, &[s], mcap::WriteOptions::new())
    }

    /// An MCAP file with one plant-state channel of `schema` text holding `states`.
    fn recording_of(schema: &str, states: &[PlantState], opts: mcap::WriteOptions) -> Vec<u8> {
        let mut bytes = Vec::new();
        {
            let mut w = opts.create(std::io::Cursor::new(&mut bytes)).unwrap();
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
            let mut buf = codec::Writer::new();
            for s in states {
                codec::encode_sample(&mut buf, &Header::default(), s);
                let h = mcap::records::MessageHeader {
                    channel_id: cid,
                    sequence: 0,
                    log_time: 1,
                    publish_time: 1,
                };
                w.write_to_known_channel(&h, buf.bytes()).unwrap();
            }
            w.write_metadata(&mcap::records::Metadata {
                name: META_END.into(),
                metadata: BTreeMap::from([("ended".into(), "completed".into())]),
            })
            .unwrap();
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

    fn states(counts: &[u32]) -> Vec<PlantState> {
        counts
            .iter()
            .enumerate()
            .map(|(i, &count)| PlantState {
                count,
                time_s: i as f64,
                ..Default::default()
            })
            .collect()
    }

    fn read_times(file: &[u8]) -> (Vec<f64>, Contents) {
        let mut times = Vec::new();
        let c = read(file, |it| {
            if let Item::State(_, s) = it {
                times.push(s.time_s);
            }
        });
        (times, c)
    }

    #[test]
    fn a_count_above_max_uavs_stops_reading_with_the_reason() {
        let schema = codec::sample_schema::<PlantState>();
        let file = recording_of(&schema, &states(&[16, 17, 8]), mcap::WriteOptions::new());
        let (times, c) = read_times(&file);
        assert_eq!(times, vec![0.0], "the samples before the bad one are read");
        let e = c.error.expect("an error");
        assert!(
            matches!(
                e,
                ReadError::Decode {
                    source: codec::DecodeError::OutOfRange { value: 17, .. },
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "/acts/plant_state: CDR decode: PlantState.count = 17, above its capacity 16"
        );
    }

    #[test]
    fn not_an_mcap_file_is_said_so() {
        for bytes in [
            &b""[..],
            b"garbage, not a recording",
            &[0x89, b'M', b'C', b'A'],
        ] {
            let c = read(bytes, |_| panic!("no item"));
            let e = c.error.expect("an error").to_string();
            assert!(e.starts_with("not an MCAP file"), "{e}");
            let e = head(bytes).error.expect("an error").to_string();
            assert!(e.starts_with("not an MCAP file"), "{e}");
        }
    }

    #[test]
    fn a_cut_or_damaged_recording_is_an_error_never_a_panic() {
        let schema = codec::sample_schema::<PlantState>();
        for opts in [
            mcap::WriteOptions::new(),
            mcap::WriteOptions::new().compression(None),
        ] {
            let file = recording_of(&schema, &states(&[8, 8, 8]), opts);
            let (times, c) = read_times(&file);
            assert_eq!(times.len(), 3);
            assert!(c.complete(), "{:?}", c.error);
            // Cut before the last record: what was read, and never taken for complete.
            let end = file
                .windows(META_END.len())
                .position(|w| w == META_END.as_bytes())
                .unwrap();
            for cut in 0..end {
                let (times, c) = read_times(&file[..cut]);
                assert!(times.len() <= 3);
                assert!(!c.complete(), "cut at {cut}");
                if cut < 8 {
                    assert!(c.error.is_some(), "cut at {cut}: no error");
                }
                let _ = head(&file[..cut]);
            }
            // Any byte damaged: no panic (the reader has no checksum to catch every one).
            for i in 0..file.len() {
                let mut bad = file.clone();
                bad[i] ^= 0xff;
                let _ = read_times(&bad);
                let _ = head(&bad);
            }
        }
    }

    /// A monitor killed while it writes a chunk leaves that chunk cut short: the samples of
    /// its written part are read, in order, and the cut is still the error; a complete chunk
    /// that is damaged gives none of its samples.
    #[test]
    fn the_written_part_of_a_chunk_cut_by_a_crash_is_read_and_a_damaged_chunk_is_not() {
        let schema = codec::sample_schema::<PlantState>();
        let many: Vec<PlantState> = (0..400)
            .map(|i| PlantState {
                count: 8,
                time_s: i as f64,
                disturbance_payload: [i as f64 * 0.37, (i * i) as f64 * 1e-3, -(i as f64)],
                ..Default::default()
            })
            .collect();
        for opts in [
            mcap::WriteOptions::new(),
            mcap::WriteOptions::new().compression(None),
        ] {
            let file = recording_of(&schema, &many, opts.chunk_size(Some(64 << 20)));
            let chunk = 8 + file[8..]
                .windows(1)
                .position(|w| w[0] == 0x06)
                .expect("a chunk");
            let len = u64::from_le_bytes(file[chunk + 1..chunk + 9].try_into().unwrap()) as usize;
            let cut = chunk + 9 + len * 4 / 5;
            let (times, c) = read_times(&file[..cut]);
            assert!(!times.is_empty(), "nothing read from the cut chunk");
            assert!(times.len() < many.len());
            let expected: Vec<f64> = (0..times.len()).map(|i| i as f64).collect();
            assert_eq!(times, expected, "not the chunk's first samples, in order");
            let e = c.error.expect("the cut is the error").to_string();
            assert!(e.contains("ended in the middle of a record"), "{e}");

            let mut bad = file.clone();
            bad[chunk + 9 + len / 2] ^= 0x5a;
            let (times, c) = read_times(&bad);
            assert!(
                times.is_empty(),
                "{} samples of a damaged chunk",
                times.len()
            );
            assert!(c.error.is_some());
        }
    }

    #[test]
    fn a_huge_record_length_is_refused_not_allocated() {
        let schema = codec::sample_schema::<PlantState>();
        let mut file = recording_of(
            &schema,
            &states(&[8]),
            mcap::WriteOptions::new().compression(None),
        );
        // A chunk's CRC at 0 is not checked (the chunk record: opcode 0x06, u64 length,
        // start and end time, uncompressed size, then the u32 CRC).
        let chunk = file.windows(1).position(|w| w[0] == 0x06).unwrap();
        file[chunk + 33..chunk + 37].fill(0);
        // The message record: opcode 0x05, then its u64 length, then channel id 1.
        let at = file
            .windows(12)
            .position(|w| w[0] == 0x05 && w[9..11] == [1, 0])
            .expect("the message record");
        file[at + 1..at + 9].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let (times, c) = read_times(&file);
        assert!(times.is_empty());
        let e = c.error.expect("an error").to_string();
        assert!(e.contains("reading stopped after 0 messages"), "{e}");
        assert!(e.contains("exceeds limit"), "{e}");
    }

    #[test]
    fn a_floor_sample_at_the_end_of_time_does_not_overflow() {
        let f = FloorSample {
            seq: u64::MAX,
            release_ns: u64::MAX,
            lateness_ns: u64::MAX,
        };
        assert_eq!(stamp_of(&Item::Floor(&f)).unwrap().publish_ns, u64::MAX);
    }
}
