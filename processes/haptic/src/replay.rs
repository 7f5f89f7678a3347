//! The replay driver's input: the operator commands of a recording, indexed by the tick they
//! were issued at (tick 0 is the session's first plant state).
//!
//! The recording is untrusted input: the table is sized by the replayed session's tick count,
//! never by a recorded tick alone, and it is at most [`MAX_TICKS`] long. Commands past the
//! session's end are dropped (a replay may be shorter than the recording); a command with a
//! tick past [`MAX_TICKS`] is refused.

use acts_recording::{Item, ReadError};
use acts_shm_types::HapticCommand;

/// Longest session a replay holds: 2^22 ticks (70 min at the default 1 kHz plant), a table of
/// 512 MiB. Its recording would be over 10 GB.
pub const MAX_TICKS: u64 = 1 << 22;

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("a session of {ticks} ticks is longer than a replay holds ({MAX_TICKS} ticks)")]
    SessionTooLong { ticks: u64 },
    #[error(
        "a recorded operator command has tick {tick}, beyond any session a replay holds \
         ({MAX_TICKS} ticks): the file is damaged or not an acts recording"
    )]
    TickOutOfRange { tick: u64 },
    #[error("the recording has no operator command{}", because(.0))]
    NoCommand(Option<ReadError>),
}

fn because(e: &Option<ReadError>) -> String {
    e.as_ref().map(|e| format!(" ({e})")).unwrap_or_default()
}

/// The recorded operator commands of one session.
#[derive(Debug)]
pub struct Replay {
    commands: Vec<Option<HapticCommand>>,
    /// Commands recorded after the replayed session's last tick.
    pub dropped: u64,
    /// Why reading stopped early, if it did (the commands read before are kept).
    pub error: Option<ReadError>,
}

impl Replay {
    /// The commands of `recording` (the file's bytes) for a session of `session_ticks` ticks.
    pub fn from_recording(recording: &[u8], session_ticks: u64) -> Result<Self, ReplayError> {
        if session_ticks > MAX_TICKS {
            return Err(ReplayError::SessionTooLong {
                ticks: session_ticks,
            });
        }
        let mut commands: Vec<Option<HapticCommand>> = Vec::new();
        let mut dropped = 0;
        let mut refused = None;
        let contents = acts_recording::read(recording, |item| {
            let Item::Command(h, c) = item else { return };
            if h.tick > MAX_TICKS {
                refused.get_or_insert(h.tick);
            } else if h.tick > session_ticks {
                dropped += 1;
            } else {
                // Bounded by session_ticks <= MAX_TICKS.
                let k = h.tick as usize;
                if commands.len() <= k {
                    commands.resize(k + 1, None);
                }
                commands[k] = Some(*c);
            }
        });
        if let Some(tick) = refused {
            return Err(ReplayError::TickOutOfRange { tick });
        }
        if commands.is_empty() {
            return Err(ReplayError::NoCommand(contents.error));
        }
        Ok(Self {
            commands,
            dropped,
            error: contents.error,
        })
    }

    /// Ticks covered, up to the last recorded command's.
    pub fn ticks(&self) -> usize {
        self.commands.len()
    }

    /// The command recorded at `tick`, as it was; none recorded: no input.
    pub fn command(&self, tick: u64) -> HapticCommand {
        usize::try_from(tick)
            .ok()
            .and_then(|k| self.commands.get(k).copied().flatten())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_recording::codec;
    use acts_recording::topic;
    use acts_shm_types::Header;
    use std::collections::BTreeMap;

    /// A recording holding one operator command at each of `ticks`.
    fn recording(ticks: &[u64]) -> Vec<u8> {
        let mut bytes = Vec::new();
        let mut w = mcap::Writer::new(std::io::Cursor::new(&mut bytes)).unwrap();
        let sid = w
            .add_schema(
                &codec::sample_schema_name::<HapticCommand>(),
                "ros2msg",
                codec::sample_schema::<HapticCommand>().as_bytes(),
            )
            .unwrap();
        let cid = w
            .add_channel(sid, topic::HAPTIC_COMMAND, "cdr", &BTreeMap::new())
            .unwrap();
        let mut buf = codec::Writer::new();
        for (i, &tick) in ticks.iter().enumerate() {
            let h = Header {
                seq: i as u64,
                tick,
                ..Default::default()
            };
            let c = HapticCommand {
                elevation_rate: tick as f64,
                ..Default::default()
            };
            codec::encode_sample(&mut buf, &h, &c);
            let mh = mcap::records::MessageHeader {
                channel_id: cid,
                sequence: i as u32,
                log_time: i as u64,
                publish_time: i as u64,
            };
            w.write_to_known_channel(&mh, buf.bytes()).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        bytes
    }

    #[test]
    fn commands_are_indexed_by_their_tick() {
        let r = Replay::from_recording(&recording(&[0, 1, 3]), 10).unwrap();
        assert_eq!(r.ticks(), 4);
        assert_eq!(r.command(3).elevation_rate, 3.0);
        assert_eq!(r.command(2), HapticCommand::default());
        assert_eq!(r.command(u64::MAX), HapticCommand::default());
        assert!(r.error.is_none(), "{:?}", r.error);
    }

    #[test]
    fn commands_after_the_session_are_dropped_not_allocated() {
        let r = Replay::from_recording(&recording(&[0, 5, MAX_TICKS]), 5).unwrap();
        assert_eq!(r.ticks(), 6);
        assert_eq!(r.dropped, 1);
    }

    #[test]
    fn a_huge_tick_is_refused() {
        let e = Replay::from_recording(&recording(&[0, u64::MAX]), 100).unwrap_err();
        assert!(
            matches!(e, ReplayError::TickOutOfRange { tick: u64::MAX }),
            "{e}"
        );
        assert!(e.to_string().contains("not an acts recording"), "{e}");
        let e = Replay::from_recording(&recording(&[0]), MAX_TICKS + 1).unwrap_err();
        assert!(matches!(e, ReplayError::SessionTooLong { .. }), "{e}");
    }

    #[test]
    fn a_damaged_recording_is_an_error_not_a_panic() {
        let e = Replay::from_recording(b"not an mcap file", 100).unwrap_err();
        assert!(matches!(e, ReplayError::NoCommand(Some(_))), "{e}");
        assert!(e.to_string().contains("magic"), "{e}");
        let file = recording(&[0, 1, 2]);
        for cut in [8, file.len() / 2, file.len() - 1] {
            // Cut anywhere: the commands before the cut, or a clear error.
            match Replay::from_recording(&file[..cut], 100) {
                Ok(r) => assert!(r.ticks() <= 3),
                Err(e) => assert!(matches!(e, ReplayError::NoCommand(_)), "{e}"),
            }
        }
    }
}
