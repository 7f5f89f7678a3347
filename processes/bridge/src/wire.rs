//! The bridge's frames: what one sample looks like on the link.
//!
//! A frame is a [`LinkHeader`], the sample's [`Header`] and the sample itself, each as its
//! bytes (`bytemuck::Pod`: `#[repr(C)]`, no padding; both sides are one build, checked by
//! [`LinkHeader::layout`]). Little-endian machines only, as the samples themselves are.
//!
//! Times in a link header are the sender's CLOCK_MONOTONIC (ns). `echo_ns` returns the
//! `sent_ns` of the newest frame the sender has had from its peer and `echo_held_ns` how long
//! it had held it: the peer gets its round trip from its own clock alone (NTP's trick), so
//! the two machines' clocks need not agree.

use acts_shm_types::{CycleStats, HapticCommand, Header, LAYOUT_VERSION, PlantState};
use bytemuck::{Pod, Zeroable};

/// "ACTS", little-endian.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ACTS");

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Station to vehicle: the operator command.
    Command = 1,
    /// Station to vehicle: the haptic process's cycle statistics (for the vehicle's report).
    Stats = 2,
    /// Vehicle to station: the plant state.
    State = 3,
}

impl Kind {
    fn from_u32(k: u32) -> Option<Self> {
        match k {
            1 => Some(Kind::Command),
            2 => Some(Kind::Stats),
            3 => Some(Kind::State),
            _ => None,
        }
    }

    /// Bytes of the sample a frame of this kind carries.
    pub fn payload_len(self) -> usize {
        match self {
            Kind::Command => size_of::<HapticCommand>(),
            Kind::Stats => size_of::<CycleStats>(),
            Kind::State => size_of::<PlantState>(),
        }
    }

    /// The Zenoh key of this kind's frames in `session`'s namespace.
    pub fn key(self, namespace: &str) -> String {
        let what = match self {
            Kind::Command => "command",
            Kind::Stats => "stats/haptic",
            Kind::State => "state",
        };
        format!("acts/{namespace}/{what}")
    }
}

/// First part of every frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct LinkHeader {
    pub magic: u32,
    /// [`LAYOUT_VERSION`] of the sender's samples.
    pub layout: u32,
    pub kind: u32,
    pub _pad: u32,
    /// Per kind and sender, from 0: gaps are lost frames, a step back a reordered one.
    pub seq: u64,
    pub sent_ns: u64,
    /// `sent_ns` of the newest frame received from the peer (0: none yet) and how long ago.
    pub echo_ns: u64,
    pub echo_held_ns: u64,
}

const LINK: usize = size_of::<LinkHeader>();
const HEADER: usize = size_of::<Header>();

/// Why a frame was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("frame of {0} bytes is shorter than its headers")]
    Short(usize),
    #[error("not an acts frame (magic {0:#010x})")]
    Magic(u32),
    #[error("sample layout v{0}, this build has v{LAYOUT_VERSION}: both sides must be one build")]
    Layout(u32),
    #[error("unknown frame kind {0}")]
    Kind(u32),
    #[error("a {kind:?} frame carries {got} bytes, not {want}")]
    Size { kind: Kind, got: usize, want: usize },
}

/// Writes a frame of `kind` into `buf` (cleared first; its capacity is kept).
pub fn encode<T: Pod>(
    buf: &mut Vec<u8>,
    kind: Kind,
    link: LinkHeader,
    header: &Header,
    sample: &T,
) {
    debug_assert_eq!(size_of::<T>(), kind.payload_len());
    let link = LinkHeader {
        magic: MAGIC,
        layout: LAYOUT_VERSION,
        kind: kind as u32,
        ..link
    };
    buf.clear();
    buf.extend_from_slice(bytemuck::bytes_of(&link));
    buf.extend_from_slice(bytemuck::bytes_of(header));
    buf.extend_from_slice(bytemuck::bytes_of(sample));
}

/// A frame read back: its kind, link header, sample header and the sample's bytes.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    pub kind: Kind,
    pub link: LinkHeader,
    pub header: Header,
    payload: &'a [u8],
}

impl Frame<'_> {
    /// The sample, if `T` is what the frame carries.
    pub fn sample<T: Pod>(&self) -> Option<T> {
        (self.payload.len() == size_of::<T>()).then(|| bytemuck::pod_read_unaligned(self.payload))
    }
}

/// Checks and splits a frame (any alignment: the link's buffers are bytes).
pub fn decode(bytes: &[u8]) -> Result<Frame<'_>, WireError> {
    if bytes.len() < LINK + HEADER {
        return Err(WireError::Short(bytes.len()));
    }
    let link: LinkHeader = bytemuck::pod_read_unaligned(&bytes[..LINK]);
    if link.magic != MAGIC {
        return Err(WireError::Magic(link.magic));
    }
    if link.layout != LAYOUT_VERSION {
        return Err(WireError::Layout(link.layout));
    }
    let kind = Kind::from_u32(link.kind).ok_or(WireError::Kind(link.kind))?;
    let payload = &bytes[LINK + HEADER..];
    if payload.len() != kind.payload_len() {
        return Err(WireError::Size {
            kind,
            got: payload.len(),
            want: kind.payload_len(),
        });
    }
    Ok(Frame {
        kind,
        link,
        header: bytemuck::pod_read_unaligned(&bytes[LINK..LINK + HEADER]),
        payload,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_goes_through_a_frame_unchanged_at_any_alignment() {
        let mut st = PlantState {
            count: 8,
            time_s: 1.25,
            ..Default::default()
        };
        st.measured.payload_position = [1.0, -2.0, 4.0];
        st.clearance_obstacle[31] = [0.5, 0.25, f64::MAX];
        let h = Header {
            tick: 1250,
            origin_ns: 77,
            flags: acts_shm_types::FLAG_END,
            ..Default::default()
        };
        let mut buf = Vec::new();
        let link = LinkHeader {
            seq: 9,
            sent_ns: 123,
            echo_ns: 45,
            echo_held_ns: 6,
            ..Default::default()
        };
        encode(&mut buf, Kind::State, link, &h, &st);
        // Shifted by one byte: the receiver's buffer need not be aligned.
        let mut shifted = vec![0u8];
        shifted.extend_from_slice(&buf);
        let f = decode(&shifted[1..]).unwrap();
        assert_eq!(f.kind, Kind::State);
        assert_eq!(
            (
                f.link.seq,
                f.link.sent_ns,
                f.link.echo_ns,
                f.link.echo_held_ns
            ),
            (9, 123, 45, 6)
        );
        assert_eq!(f.header, h);
        assert_eq!(f.sample::<PlantState>(), Some(st));
        assert_eq!(f.sample::<HapticCommand>(), None);
    }

    #[test]
    fn foreign_short_and_mismatched_frames_are_refused() {
        let mut buf = Vec::new();
        encode(
            &mut buf,
            Kind::Command,
            LinkHeader::default(),
            &Header::default(),
            &HapticCommand::default(),
        );
        assert_eq!(decode(&buf[..10]).unwrap_err(), WireError::Short(10));
        let mut bad = buf.clone();
        bad[0] = b'X';
        assert!(matches!(decode(&bad), Err(WireError::Magic(_))));
        let mut bad = buf.clone();
        bad[4] = bad[4].wrapping_add(1);
        assert!(matches!(decode(&bad), Err(WireError::Layout(_))));
        let mut bad = buf.clone();
        bad[8] = 9;
        assert_eq!(decode(&bad).unwrap_err(), WireError::Kind(9));
        // A command frame cut short by a byte.
        let e = decode(&buf[..buf.len() - 1]).unwrap_err();
        assert!(
            matches!(
                e,
                WireError::Size {
                    kind: Kind::Command,
                    ..
                }
            ),
            "{e}"
        );
    }
}
