//! A playout buffer for the operator commands a vehicle's bridge receives: it passes them on
//! at most one per `period`, in order, so that a burst (frames held up behind a late one, as
//! TCP delivers) reaches the generator as the steady stream the station sent, one per
//! cycle, instead of one cycle for the whole burst. The generator steps once per command it
//! is woken by, so a burst of five would otherwise cost it four cycles of its time (measured
//! at 500 ms with 5 ms of jitter and 10 % loss: 44 % of the plant's ticks).
//!
//! The buffer drains a little faster than the station sends (`period` under its cycle), so no
//! backlog stands; past `max_backlog` frames the oldest are dropped (counted), so the added
//! delay stays under `max_backlog * period`. Buffers are allocated at start.

pub struct Playout {
    slots: Vec<Vec<u8>>,
    /// Index of the oldest queued frame, and how many are queued.
    head: usize,
    len: usize,
    period_ns: u64,
    next_ns: u64,
    pub skipped: u64,
}

impl Playout {
    /// Up to `max_backlog` frames of up to `frame_bytes`, one out per `period_ns`.
    pub fn new(max_backlog: usize, frame_bytes: usize, period_ns: u64) -> Self {
        Self {
            slots: (0..max_backlog.max(1))
                .map(|_| Vec::with_capacity(frame_bytes))
                .collect(),
            head: 0,
            len: 0,
            period_ns,
            next_ns: 0,
            skipped: 0,
        }
    }

    /// Queues a frame; a full buffer drops its oldest.
    pub fn push(&mut self, frame: &[u8]) {
        let n = self.slots.len();
        if self.len == n {
            self.head = (self.head + 1) % n;
            self.len -= 1;
            self.skipped += 1;
        }
        let slot = &mut self.slots[(self.head + self.len) % n];
        slot.clear();
        slot.extend_from_slice(frame);
        self.len += 1;
    }

    /// When the next frame may go, if one is queued.
    pub fn next_release(&self) -> Option<u64> {
        (self.len > 0).then_some(self.next_ns)
    }

    /// Hands `f` the oldest frame if one is queued and its time has come.
    pub fn pop(&mut self, now_ns: u64, f: impl FnOnce(&[u8])) -> bool {
        if self.len == 0 || now_ns < self.next_ns {
            return false;
        }
        f(&self.slots[self.head]);
        self.head = (self.head + 1) % self.slots.len();
        self.len -= 1;
        // From the later of the schedule and now: a quiet link does not bank releases.
        self.next_ns = self.next_ns.max(now_ns) + self.period_ns;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn drain(p: &mut Playout, now: u64) -> Vec<u8> {
        let mut out = Vec::new();
        while p.pop(now, |b| out.push(b[0])) {}
        out
    }

    #[test]
    fn a_burst_goes_out_one_per_period_in_order() {
        let mut p = Playout::new(8, 4, 900_000);
        // A steady stream passes at once.
        p.push(&[1]);
        assert_eq!(drain(&mut p, 0), [1]);
        p.push(&[2]);
        assert_eq!(drain(&mut p, MS), [2]);
        // Five held up behind a late one arrive together at 10 ms.
        for k in 3..8 {
            p.push(&[k]);
        }
        let mut out = Vec::new();
        for t in (10 * MS..15 * MS).step_by(100_000) {
            out.extend(drain(&mut p, t));
        }
        assert_eq!(out, [3, 4, 5, 6, 7], "all out within 5 ms, in order");
        assert_eq!(p.next_release(), None);
        // They were spread: the fifth no sooner than four periods after the first.
        let mut q = Playout::new(8, 4, 900_000);
        for k in 0..5 {
            q.push(&[k]);
        }
        assert_eq!(drain(&mut q, 20 * MS), [0]);
        assert_eq!(drain(&mut q, 20 * MS + 899_999), Vec::<u8>::new());
        assert_eq!(drain(&mut q, 20 * MS + 900_000), [1]);
        assert_eq!(q.skipped, 0);
    }

    #[test]
    fn a_backlog_past_its_bound_drops_the_oldest() {
        let mut p = Playout::new(3, 4, 900_000);
        for k in 0..5 {
            p.push(&[k]);
        }
        assert_eq!(p.skipped, 2);
        let mut out = Vec::new();
        for t in (0..5 * MS).step_by(100_000) {
            out.extend(drain(&mut p, t));
        }
        assert_eq!(out, [2, 3, 4]);
    }
}
