//! Per-cycle statistics in HDR histograms (ns resolution, 3 significant digits).
//!
//! Recording never allocates: the histograms are sized at start-up for 1 ns .. 100 s and
//! values outside are clamped. Percentiles are computed only when a snapshot is published.

use acts_shm_types::{CycleStats, Percentiles};
use hdrhistogram::Histogram;

const MAX_NS: u64 = 100_000_000_000;

#[derive(Debug, Clone)]
pub struct Hist(Histogram<u64>);

impl Default for Hist {
    fn default() -> Self {
        Self::new()
    }
}

impl Hist {
    pub fn new() -> Self {
        let mut h = Histogram::new_with_bounds(1, MAX_NS, 3).expect("static histogram bounds");
        h.auto(false);
        Self(h)
    }

    pub fn record_ns(&mut self, ns: u64) {
        let _ = self.0.record(ns.clamp(1, MAX_NS));
    }

    pub fn len(&self) -> u64 {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// p50, p99, p99.9 and max in microseconds.
    pub fn percentiles_us(&self) -> Percentiles {
        if self.0.is_empty() {
            return Percentiles::default();
        }
        let q = |x: f64| self.0.value_at_quantile(x) as f64 / 1e3;
        Percentiles {
            p50: q(0.5),
            p99: q(0.99),
            p999: q(0.999),
            max: self.0.max() as f64 / 1e3,
            count: self.0.len(),
        }
    }
}

/// What one process records every cycle.
#[derive(Debug, Clone)]
pub struct CycleRecorder {
    pub name: String,
    pub period_us: f64,
    pub deadline_us: f64,
    pub cycles: u64,
    pub deadline_misses: u64,
    pub stale_cycles: u64,
    pub step_errors: u64,
    pub lateness: Hist,
    pub compute: Hist,
    pub compute_cpu: Hist,
    /// CPU time from one wake-up to the next (the loop records it, not [`Self::record`]).
    pub cycle_cpu: Hist,
    pub input_age: Hist,
    pub chain: Hist,
    pub rt_flags: u32,
}

impl CycleRecorder {
    pub fn new(name: &str, period_us: f64, deadline_us: f64) -> Self {
        Self {
            name: name.to_string(),
            period_us,
            deadline_us,
            cycles: 0,
            deadline_misses: 0,
            stale_cycles: 0,
            step_errors: 0,
            lateness: Hist::new(),
            compute: Hist::new(),
            compute_cpu: Hist::new(),
            cycle_cpu: Hist::new(),
            input_age: Hist::new(),
            chain: Hist::new(),
            rt_flags: 0,
        }
    }

    /// One finished cycle: `release_ns` is when it was due (timer instant or the publish time
    /// of its trigger), `wake_ns` when it started, `done_ns` when its output was sent;
    /// `cpu_ns` the thread's CPU time between wake and done, on the cycles that sample it.
    pub fn record(
        &mut self,
        release_ns: u64,
        wake_ns: u64,
        done_ns: u64,
        cpu_ns: Option<u64>,
        input_age_ns: Option<u64>,
    ) {
        self.cycles += 1;
        self.lateness.record_ns(wake_ns.saturating_sub(release_ns));
        self.compute.record_ns(done_ns.saturating_sub(wake_ns));
        if let Some(cpu) = cpu_ns {
            self.compute_cpu.record_ns(cpu);
        }
        if let Some(a) = input_age_ns {
            self.input_age.record_ns(a);
        }
        if (done_ns.saturating_sub(release_ns)) as f64 > self.deadline_us * 1e3 {
            self.deadline_misses += 1;
        }
    }

    pub fn snapshot(&self, final_: bool) -> CycleStats {
        let mut s = CycleStats {
            cycles: self.cycles,
            deadline_misses: self.deadline_misses,
            stale_cycles: self.stale_cycles,
            step_errors: self.step_errors,
            period_us: self.period_us,
            deadline_us: self.deadline_us,
            wake_lateness: self.lateness.percentiles_us(),
            compute: self.compute.percentiles_us(),
            compute_cpu: self.compute_cpu.percentiles_us(),
            cycle_cpu: self.cycle_cpu.percentiles_us(),
            input_age: self.input_age.percentiles_us(),
            chain_latency: self.chain.percentiles_us(),
            rt_flags: self.rt_flags,
            final_: final_ as u32,
            ..Default::default()
        };
        s.set_process_name(&self.name);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = Hist::new();
        for i in 1..=1000u64 {
            h.record_ns(i * 1000); // 1 .. 1000 us
        }
        let p = h.percentiles_us();
        assert!((p.p50 - 500.0).abs() < 1.0, "{p:?}");
        assert!((p.p99 - 990.0).abs() < 2.0, "{p:?}");
        assert!((p.max - 1000.0).abs() < 1.0, "{p:?}");
        assert_eq!(p.count, 1000);
    }

    #[test]
    fn deadline_misses_count_from_release() {
        let mut r = CycleRecorder::new("t", 1000.0, 500.0);
        r.record(0, 100_000, 400_000, Some(250_000), None); // done 400 us after release: on time
        r.record(0, 450_000, 600_000, Some(150_000), Some(10)); // 600 us: miss
        assert_eq!(r.cycles, 2);
        assert_eq!(r.deadline_misses, 1);
        let s = r.snapshot(true);
        assert_eq!(s.final_, 1);
        assert_eq!(s.process_name(), "t");
        assert_eq!(s.input_age.count, 1);
        // Wall compute 300 and 150 us; CPU time 250 and 150 us.
        assert!((s.compute.max - 300.0).abs() < 1.0, "{:?}", s.compute);
        assert!(
            (s.compute_cpu.max - 250.0).abs() < 1.0,
            "{:?}",
            s.compute_cpu
        );
    }
}
