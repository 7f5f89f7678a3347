//! What the bridge sees of its link: frames received, lost and reordered, the round trip, and
//! silences.
//!
//! Sequence numbers count per frame kind and sender: a gap is frames lost, a step back a frame
//! overtaken by a newer one (dropped: a late plant state or command is worse than none, the
//! receivers hold on age). The round trip comes from the echo in every frame
//! ([`crate::wire::LinkHeader`]): now minus our own stamp it returns, minus the time the peer
//! held it, all on this machine's clock. A silence is no frame for longer than the limit; it
//! ends with the next frame.

use crate::wire::{Kind, LinkHeader};
use acts_kit::stats::Hist;
use serde_json::{Value, json};

/// Silences kept for the report; longer lists are counted.
pub const MAX_SILENCES: usize = 256;

/// Whether a received frame is passed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Fresh,
    /// Older than one already passed on.
    Overtaken,
}

/// A change in the link's liveness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Liveness {
    /// No frame for longer than the limit since `last_ns`.
    Silent { last_ns: u64 },
    /// A frame again after `silent_ms` of silence.
    Back { silent_ms: f64 },
}

#[derive(Debug, Clone)]
pub struct LinkStats {
    next_seq: [Option<u64>; 4],
    pub received: u64,
    pub lost: u64,
    pub reordered: u64,
    pub refused: u64,
    rtt: Hist,
    last_frame_ns: Option<u64>,
    silent_since: Option<u64>,
    silences_ms: Vec<f64>,
    silences_not_listed: u64,
}

impl Default for LinkStats {
    fn default() -> Self {
        Self {
            next_seq: [None; 4],
            received: 0,
            lost: 0,
            reordered: 0,
            refused: 0,
            rtt: Hist::new(),
            last_frame_ns: None,
            silent_since: None,
            silences_ms: Vec::with_capacity(MAX_SILENCES),
            silences_not_listed: 0,
        }
    }
}

impl LinkStats {
    /// A frame of `kind` with link header `link`, taken off the link at `now_ns`.
    pub fn on_frame(
        &mut self,
        kind: Kind,
        link: &LinkHeader,
        now_ns: u64,
    ) -> (Verdict, Option<Liveness>) {
        self.received += 1;
        let back = self.silent_since.take().map(|from| {
            let ms = now_ns.saturating_sub(from) as f64 * 1e-6;
            if self.silences_ms.len() < MAX_SILENCES {
                self.silences_ms.push(ms);
            } else {
                self.silences_not_listed += 1;
            }
            Liveness::Back { silent_ms: ms }
        });
        self.last_frame_ns = Some(now_ns);
        if link.echo_ns != 0 && now_ns >= link.echo_ns + link.echo_held_ns {
            self.rtt
                .record_ns(now_ns - link.echo_ns - link.echo_held_ns);
        }
        let next = &mut self.next_seq[kind as usize];
        let verdict = match *next {
            Some(n) if link.seq < n => {
                // Counted lost when its successor came; it came after all, too late.
                self.reordered += 1;
                self.lost = self.lost.saturating_sub(1);
                Verdict::Overtaken
            }
            Some(n) => {
                self.lost += link.seq - n;
                *next = Some(link.seq + 1);
                Verdict::Fresh
            }
            None => {
                *next = Some(link.seq + 1);
                Verdict::Fresh
            }
        };
        (verdict, back)
    }

    /// A frame that did not decode.
    pub fn on_refused(&mut self) {
        self.refused += 1;
    }

    /// Looks at the time since the last frame: a silence begins past `limit_ns`.
    pub fn poll(&mut self, now_ns: u64, limit_ns: u64) -> Option<Liveness> {
        let last = self.last_frame_ns?;
        if self.silent_since.is_none() && now_ns.saturating_sub(last) > limit_ns {
            self.silent_since = Some(last);
            return Some(Liveness::Silent { last_ns: last });
        }
        None
    }

    pub fn silent(&self) -> bool {
        self.silent_since.is_some()
    }

    /// The `network` object of the report (this side's view; times in ms).
    pub fn json(&self) -> Value {
        let p = self.rtt.percentiles_us();
        let ms = |us: f64| us * 1e-3;
        json!({
            "received": self.received,
            "lost": self.lost,
            "reordered": self.reordered,
            "refused": self.refused,
            "rtt_ms": {
                "p50": ms(p.p50), "p99": ms(p.p99), "p999": ms(p.p999), "max": ms(p.max),
                "count": p.count,
            },
            "silences_ms": self.silences_ms,
            "silences_not_listed": self.silences_not_listed,
            "silent_now": self.silent(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(seq: u64, echo_ns: u64, held: u64) -> LinkHeader {
        LinkHeader {
            seq,
            echo_ns,
            echo_held_ns: held,
            ..Default::default()
        }
    }

    #[test]
    fn gaps_are_lost_and_a_late_frame_is_reordered_not_lost() {
        let mut s = LinkStats::default();
        let k = Kind::State;
        assert_eq!(s.on_frame(k, &link(0, 0, 0), 10).0, Verdict::Fresh);
        assert_eq!(s.on_frame(k, &link(1, 0, 0), 20).0, Verdict::Fresh);
        // 2 and 3 missing...
        assert_eq!(s.on_frame(k, &link(4, 0, 0), 30).0, Verdict::Fresh);
        assert_eq!(s.lost, 2);
        // ...3 comes after 4: overtaken, and not lost after all.
        assert_eq!(s.on_frame(k, &link(3, 0, 0), 40).0, Verdict::Overtaken);
        assert_eq!((s.lost, s.reordered, s.received), (1, 1, 4));
        // Another kind counts on its own.
        assert_eq!(
            s.on_frame(Kind::Command, &link(0, 0, 0), 50).0,
            Verdict::Fresh
        );
        assert_eq!(s.lost, 1);
    }

    #[test]
    fn the_round_trip_is_measured_on_our_clock_without_the_peers_hold() {
        let mut s = LinkStats::default();
        // We sent at 1.000 ms; the peer held our frame 0.3 ms before its reply left; the reply
        // arrives at 3.300 ms: 2 ms on the wire both ways.
        s.on_frame(Kind::State, &link(0, 1_000_000, 300_000), 3_300_000);
        let rtt = s.json()["rtt_ms"]["p50"].as_f64().unwrap();
        assert!((rtt - 2.0).abs() < 0.01, "{rtt}");
    }

    #[test]
    fn a_silence_begins_past_the_limit_and_ends_with_the_next_frame() {
        let mut s = LinkStats::default();
        assert_eq!(s.poll(100_000_000, 20_000_000), None, "nothing heard yet");
        s.on_frame(Kind::State, &link(0, 0, 0), 1_000_000);
        assert_eq!(s.poll(15_000_000, 20_000_000), None);
        assert_eq!(
            s.poll(22_000_000, 20_000_000),
            Some(Liveness::Silent { last_ns: 1_000_000 })
        );
        assert_eq!(s.poll(30_000_000, 20_000_000), None, "reported once");
        let (_, back) = s.on_frame(Kind::State, &link(1, 0, 0), 51_000_000);
        assert_eq!(back, Some(Liveness::Back { silent_ms: 50.0 }));
        assert_eq!(s.json()["silences_ms"][0].as_f64(), Some(50.0));
        assert!(!s.silent());
    }
}
