//! Injected delay, jitter and loss on samples crossing the station-vehicle link (`[link]`):
//! each side's bridge applies it to what it receives, and on one machine the haptic process
//! applies it to its own input and output. For studies and tests where `tc netem` is not
//! permitted, or where lockstep must stay deterministic.
//!
//! A frame taken in at `t` is lost with probability `loss`, else released at
//! `t + delay + u` with `u` uniform in [-jitter, +jitter] (never before `t`), and never before
//! the frame ahead of it: Zenoh runs on TCP, which delivers in order, so a late frame holds
//! up the ones behind it rather than being overtaken (head-of-line blocking). Seeded, so a
//! run is repeatable. The line holds at most `capacity` frames in buffers allocated at start;
//! a frame arriving at a full line is lost (counted apart). Times in ns on any one clock.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Impairment {
    pub delay_ms: f64,
    pub jitter_ms: f64,
    /// Probability in [0, 1).
    pub loss: f64,
    pub seed: u64,
}

impl Impairment {
    /// The config's link (validated there), with the session's seed.
    pub fn of(link: &acts_config::Link, seed: u64) -> Self {
        Self {
            delay_ms: link.delay_ms,
            jitter_ms: link.jitter_ms,
            loss: link.loss,
            seed,
        }
    }

    pub fn is_none(&self) -> bool {
        self.delay_ms == 0.0 && self.jitter_ms == 0.0 && self.loss == 0.0
    }

    /// Frames in flight at most, one stream of `rate_hz`, with room to spare.
    pub fn frames_in_flight(&self, rate_hz: f64) -> usize {
        ((self.delay_ms + self.jitter_ms) * 1e-3 * rate_hz).ceil() as usize + 64
    }
}

struct Slot {
    release_ns: u64,
    /// Push order: frames due at the same time leave in it.
    order: u64,
    used: bool,
    bytes: Vec<u8>,
}

/// See the module doc.
pub struct DelayLine {
    p: Impairment,
    rng: ChaCha8Rng,
    slots: Vec<Slot>,
    /// Release time of the last frame pushed: the next one is not released before it.
    last_release_ns: u64,
    pushed: u64,
    pub dropped_injected: u64,
    pub dropped_full: u64,
}

impl DelayLine {
    /// `capacity` frames of up to `frame_bytes` each.
    pub fn new(p: Impairment, capacity: usize, frame_bytes: usize) -> Self {
        Self {
            p,
            rng: ChaCha8Rng::seed_from_u64(p.seed),
            slots: (0..capacity.max(1))
                .map(|_| Slot {
                    release_ns: 0,
                    order: 0,
                    used: false,
                    bytes: Vec::with_capacity(frame_bytes),
                })
                .collect(),
            last_release_ns: 0,
            pushed: 0,
            dropped_injected: 0,
            dropped_full: 0,
        }
    }

    /// A frame taken off the link at `now_ns`.
    pub fn push(&mut self, now_ns: u64, frame: &[u8]) {
        if self.p.loss > 0.0 && self.rng.random::<f64>() < self.p.loss {
            self.dropped_injected += 1;
            return;
        }
        let jitter = if self.p.jitter_ms > 0.0 {
            self.rng.random_range(-self.p.jitter_ms..=self.p.jitter_ms)
        } else {
            0.0
        };
        let after_ns = ((self.p.delay_ms + jitter).max(0.0) * 1e6) as u64;
        let Some(slot) = self.slots.iter_mut().find(|s| !s.used) else {
            self.dropped_full += 1;
            return;
        };
        slot.used = true;
        slot.release_ns = (now_ns + after_ns).max(self.last_release_ns);
        self.last_release_ns = slot.release_ns;
        slot.order = self.pushed;
        self.pushed += 1;
        slot.bytes.clear();
        slot.bytes.extend_from_slice(frame);
    }

    /// When the next frame is due, if one is held.
    pub fn next_due(&self) -> Option<u64> {
        self.slots
            .iter()
            .filter(|s| s.used)
            .map(|s| s.release_ns)
            .min()
    }

    /// Hands `f` the earliest frame due at `now_ns`, if any, and frees its slot.
    pub fn pop_due(&mut self, now_ns: u64, f: impl FnOnce(&[u8])) -> bool {
        let due = self
            .slots
            .iter_mut()
            .filter(|s| s.used && s.release_ns <= now_ns)
            .min_by_key(|s| (s.release_ns, s.order));
        match due {
            Some(s) => {
                s.used = false;
                f(&s.bytes);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(line: &mut DelayLine, now: u64) -> Vec<u8> {
        let mut out = Vec::new();
        while line.pop_due(now, |b| out.push(b[0])) {}
        out
    }

    #[test]
    fn frames_wait_out_the_delay_in_order() {
        let p = Impairment {
            delay_ms: 20.0,
            ..Default::default()
        };
        let mut line = DelayLine::new(p, 8, 16);
        line.push(0, &[1]);
        line.push(1_000_000, &[2]);
        assert!(drain(&mut line, 19_999_999).is_empty());
        assert_eq!(line.next_due(), Some(20_000_000));
        assert_eq!(drain(&mut line, 20_000_000), [1]);
        assert_eq!(drain(&mut line, 25_000_000), [2]);
        assert_eq!(line.next_due(), None);
    }

    #[test]
    fn loss_and_jitter_are_what_was_asked_and_repeatable() {
        let p = Impairment {
            delay_ms: 5.0,
            jitter_ms: 5.0,
            loss: 0.1,
            seed: 3,
        };
        let run = || {
            let mut line = DelayLine::new(p, 64, 4);
            let mut released = Vec::new();
            for k in 0..10_000u64 {
                line.push(k * 1_000_000, &(k as u32).to_le_bytes());
                while line.pop_due(k * 1_000_000, |b| {
                    released.push(u32::from_le_bytes(b.try_into().unwrap()))
                }) {}
            }
            (line.dropped_injected, released)
        };
        let (lost, released) = run();
        assert!((900..1100).contains(&lost), "{lost} of 10000 lost at 10 %");
        // 10 ms of spread at 1 ms spacing: in order all the same (TCP), some held up.
        assert!(released.windows(2).all(|w| w[1] > w[0]));
        // The last ~10 ms are still on the line.
        let through = released.len() as u64 + lost;
        assert!((10_000 - 12..=10_000 - 4).contains(&through), "{through}");
        assert_eq!(run(), (lost, released), "seeded: the same every run");
    }

    #[test]
    fn a_full_line_loses_and_counts_the_frame() {
        let p = Impairment {
            delay_ms: 100.0,
            ..Default::default()
        };
        let mut line = DelayLine::new(p, 2, 4);
        for k in 0..3 {
            line.push(k, &[k as u8]);
        }
        assert_eq!(line.dropped_full, 1);
        assert!(p.frames_in_flight(1000.0) >= 100, "100 ms at 1 kHz");
    }
}
