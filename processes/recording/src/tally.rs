//! Messages per channel and their first and last stamps: the report's `recording` object.
//! The monitor counts what it writes, the reader counts what it reads; both give the same
//! JSON for the same file.

use acts_shm_types::Header;
use serde_json::{Value, json};
use std::collections::BTreeMap;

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
