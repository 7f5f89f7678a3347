//! The station-vehicle link emulated inside the haptic process, when both sides run on one
//! machine and the config's `[link]` is impaired: the plant state the device sees and the
//! command the generator gets each pass through a delay line with the bridge's semantics
//! ([`acts_kit::impair`]: delay, jitter with order kept, loss).
//!
//! Time is the tick's simulated time in lockstep (a study of delay is then deterministic) and
//! the wake-up time in realtime. As through a bridge, a state is as old as the time since it
//! came through, and until the first command has come through the generator gets none
//! (it holds). Unlike a bridge, a lost command leaves the last one through in force, sent
//! again each cycle (split, the generator gets nothing and holds it for `generator.hold_ms`).
//! The chain latency the kit records does not include the emulated delay (it closes on the
//! plant state as it arrives, before the line); [`EmulatedLink::round_trip_ns`] does.

use acts_config::Link;
use acts_kit::impair::{DelayLine, Impairment};
use acts_shm_types::{HapticCommand, SystemState};

/// Bytes of the send time ahead of each frame on the lines.
const STAMP: usize = size_of::<u64>();

pub struct EmulatedLink {
    states: DelayLine,
    commands: DelayLine,
    /// A frame being put together: its send time, then the sample.
    frame: Vec<u8>,
    /// How long the last state and the last command through were on their way (ns).
    down_ns: u64,
    up_ns: u64,
    /// The newest state through the line, and when it came through.
    seen: Option<(SystemState, u64)>,
    /// Sequence number of the last plant state taken in (each goes in once).
    last_in: Option<u64>,
    /// The newest command through the line.
    released: Option<HapticCommand>,
}

impl EmulatedLink {
    /// `None` for a clean link. `rate_hz`: the loop's rate (sizes the lines).
    pub fn new(link: &Link, seed: u64, rate_hz: f64) -> Option<Self> {
        if link.is_clean() {
            return None;
        }
        let down = Impairment::of(link, seed);
        let up = Impairment::of(link, seed.wrapping_add(1));
        let n = down.frames_in_flight(rate_hz);
        let largest = size_of::<SystemState>().max(size_of::<HapticCommand>());
        Some(Self {
            states: DelayLine::new(down, n, STAMP + size_of::<SystemState>()),
            commands: DelayLine::new(up, n, STAMP + size_of::<HapticCommand>()),
            frame: Vec::with_capacity(STAMP + largest),
            down_ns: 0,
            up_ns: 0,
            seen: None,
            last_in: None,
            released: None,
        })
    }

    /// Takes in the plant's newest state (`seq` tells a new one from a repeat) and returns the
    /// newest that has come through by `now_ns`, with its age there (ns).
    pub fn state_at(
        &mut self,
        now_ns: u64,
        newest: Option<(&SystemState, u64)>,
    ) -> Option<(&SystemState, u64)> {
        if let Some((s, seq)) = newest
            && self.last_in != Some(seq)
        {
            self.last_in = Some(seq);
            stamp(&mut self.frame, now_ns, bytemuck::bytes_of(s));
            self.states.push(now_ns, &self.frame);
        }
        let (seen, down) = (&mut self.seen, &mut self.down_ns);
        while self.states.pop_due(now_ns, |b| {
            let (sent, s) = unstamp(b);
            *down = now_ns.saturating_sub(sent);
            *seen = Some((bytemuck::pod_read_unaligned(s), now_ns));
        }) {}
        self.seen
            .as_ref()
            .map(|(s, at)| (s, now_ns.saturating_sub(*at)))
    }

    /// Sends the station's command of `now_ns`; returns the newest that has come through
    /// (`None`: none yet).
    pub fn command_at(&mut self, now_ns: u64, cmd: &HapticCommand) -> Option<&HapticCommand> {
        stamp(&mut self.frame, now_ns, bytemuck::bytes_of(cmd));
        self.commands.push(now_ns, &self.frame);
        let (released, up) = (&mut self.released, &mut self.up_ns);
        while self.commands.pop_due(now_ns, |b| {
            let (sent, c) = unstamp(b);
            *up = now_ns.saturating_sub(sent);
            *released = Some(bytemuck::pod_read_unaligned(c));
        }) {}
        self.released.as_ref()
    }

    /// The link's part of the round trip: how long the last command and the last state
    /// through were on their way (ns).
    pub fn round_trip_ns(&self) -> u64 {
        self.up_ns + self.down_ns
    }

    /// Samples lost on purpose so far: (states, commands).
    pub fn lost(&self) -> (u64, u64) {
        (self.states.dropped_injected, self.commands.dropped_injected)
    }
}

/// `frame` := the send time, then `sample` (no allocation: the capacity is the largest).
fn stamp(frame: &mut Vec<u8>, sent_ns: u64, sample: &[u8]) {
    frame.clear();
    frame.extend_from_slice(&sent_ns.to_le_bytes());
    frame.extend_from_slice(sample);
}

/// The send time and the sample of a frame made by [`stamp`].
fn unstamp(frame: &[u8]) -> (u64, &[u8]) {
    let (t, sample) = frame.split_at(STAMP);
    let mut b = [0u8; STAMP];
    b.copy_from_slice(t);
    (u64::from_le_bytes(b), sample)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn state(x: f64) -> SystemState {
        SystemState {
            payload_position: [x, 0.0, 0.0],
            ..Default::default()
        }
    }

    fn command(vx: f64) -> HapticCommand {
        HapticCommand {
            velocity: [vx, 0.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn a_clean_link_is_no_link() {
        assert!(EmulatedLink::new(&Link::default(), 1, 1000.0).is_none());
    }

    #[test]
    fn both_ways_arrive_one_delay_late() {
        let link = Link {
            delay_ms: 20.0,
            ..Default::default()
        };
        let mut l = EmulatedLink::new(&link, 1, 1000.0).unwrap();
        for k in 0..100u64 {
            let now = k * MS;
            let s = state(k as f64);
            let seen = l
                .state_at(now, Some((&s, k)))
                .map(|(s, age)| (s.payload_position[0], age));
            let through = l.command_at(now, &command(k as f64)).map(|c| c.velocity[0]);
            if k < 20 {
                assert_eq!(seen, None, "tick {k}");
                assert_eq!(through, None, "tick {k}");
            } else {
                // Fresh as it comes through, 20 ticks old in the plant's time.
                assert_eq!(seen, Some(((k - 20) as f64, 0)), "tick {k}");
                assert_eq!(through, Some((k - 20) as f64), "tick {k}");
            }
        }
        assert_eq!(l.round_trip_ns(), 40 * MS, "20 ms each way");
        // A repeated sample goes in once; the last one through ages.
        let s = state(0.0);
        let (_, age) = l.state_at(200 * MS, Some((&s, 99))).unwrap();
        assert_eq!(age, 0, "the ones queued came through now");
        let (_, age) = l.state_at(205 * MS, Some((&s, 99))).unwrap();
        assert_eq!(age, 5 * MS);
    }

    #[test]
    fn loss_holds_the_last_sample_through() {
        let link = Link {
            delay_ms: 5.0,
            loss: 0.5,
            ..Default::default()
        };
        let mut l = EmulatedLink::new(&link, 7, 1000.0).unwrap();
        let mut held = 0;
        let mut last = None;
        for k in 0..1000u64 {
            let c = l
                .command_at(k * MS, &command(k as f64))
                .map(|c| c.velocity[0]);
            if c.is_some() && c == last {
                held += 1;
            }
            // Never ahead of the delay, never backwards.
            if let (Some(c), Some(p)) = (c, last) {
                assert!(c >= p && c <= (k - 5) as f64);
            }
            last = c;
        }
        let (_, lost) = l.lost();
        assert!((400..600).contains(&lost), "{lost} of 1000 at 50 %");
        assert!(
            held > 300,
            "a lost command leaves the previous one in force ({held})"
        );
    }
}
