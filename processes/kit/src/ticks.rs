//! The periodic interrupt a timed loop runs into: what a thread spinning on one CPU sees of it.
//!
//! A spinning thread reads CLOCK_MONOTONIC back to back; a gap between two reads is time the
//! CPU spent elsewhere (an interrupt, another task). The kernel's scheduler tick is a gap at
//! one phase of every tick period. A 1 kHz loop released just after that phase is late by the
//! gap's length. Measured on a 2-core VM (docs/measurements.md, "Real time"): a gap of ~8 us
//! every millisecond whose phase drifts 15-20 us/s against CLOCK_MONOTONIC, so a short session
//! can catch it on one loop and not on another.
//!
//! Conventions: times in ns of CLOCK_MONOTONIC; a phase is a time modulo the period (1 ms for
//! the timed loops), in [0, period).

use crate::clock::now_ns;

/// Time the spinning thread did not run: from the read before the gap, for `len_ns`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    pub start_ns: u64,
    pub len_ns: u64,
}

/// The periodic interrupt found in a run of [`Gap`]s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Its gaps per second.
    pub per_s: f64,
    /// Median length of its gaps (us): how late a loop released just after it is.
    pub cost_us: f64,
    /// Its phase at the first gap (us, in [0, period)).
    pub phase_us: f64,
    /// How fast its phase moves against CLOCK_MONOTONIC (us per s; negative: earlier).
    pub drift_us_per_s: f64,
}

impl Tick {
    /// Seconds for the phase to drift once around the period: the session length over which
    /// every phase of a loop meets the tick as often as any other (infinite without drift).
    pub fn turn_s(&self, period_ns: u64) -> f64 {
        period_ns as f64 / 1e3 / self.drift_us_per_s.abs()
    }
}

/// Gaps longer than this are another task's time slice, not an interrupt.
const LONGEST_INTERRUPT_NS: u64 = 100_000;
/// Phases are followed window by window; within one the drift is negligible.
const WINDOW_NS: u64 = 250_000_000;
/// Share of a window's gaps that must fall near one phase for that phase to count.
const PEAK_SHARE: f64 = 0.3;
/// A gap within this of the fitted phase belongs to the tick.
const NEAR_NS: f64 = 20_000.0;

/// Spins on `cpu` for `seconds` and returns every gap of at least `min_gap_ns`, at most
/// `capacity` of them. The buffer is written once before the spin, so that neither an
/// allocation nor a first touch of its pages (a fault) lands inside the measurement.
pub fn record(
    cpu: usize,
    seconds: f64,
    min_gap_ns: u64,
    capacity: usize,
) -> Result<Vec<Gap>, String> {
    std::thread::spawn(move || {
        if !crate::rt::pin_to_set(&[cpu]) {
            return Err(format!("could not be pinned to CPU {cpu}"));
        }
        let mut gaps = vec![
            Gap {
                start_ns: 0,
                len_ns: 0
            };
            capacity
        ];
        let mut n = 0;
        let start = now_ns();
        let end = start + (seconds * 1e9) as u64;
        let mut prev = start;
        while prev < end && n < capacity {
            let t = now_ns();
            if t.saturating_sub(prev) >= min_gap_ns {
                gaps[n] = Gap {
                    start_ns: prev,
                    len_ns: t - prev,
                };
                n += 1;
            }
            prev = t;
        }
        gaps.truncate(n);
        Ok(gaps)
    })
    .join()
    .unwrap_or_else(|_| Err("the spinning thread panicked".into()))
}

/// The phase (ns, in [0, period)) at which most of `gaps` fall, when at least [`PEAK_SHARE`]
/// of them fall within [`NEAR_NS`] of it: the densest pair of 10 us bins, refined by the mean
/// offset of the gaps near it. Not a mean of all phases: a second periodic source (seen here:
/// one every 4 ms at another phase) would pull that off the tick.
fn peak_phase(gaps: &[Gap], period_ns: u64) -> Option<f64> {
    const BINS: usize = 100;
    if gaps.len() < 10 {
        return None;
    }
    let period = period_ns as f64;
    let bin =
        |g: &Gap| ((phase(g.start_ns, period_ns) / period * BINS as f64) as usize).min(BINS - 1);
    let mut counts = [0usize; BINS];
    for g in gaps {
        counts[bin(g)] += 1;
    }
    let best = (0..BINS).max_by_key(|&b| counts[b] + counts[(b + 1) % BINS])?;
    let centre = (best + 1) as f64 * period / BINS as f64;
    let near: Vec<f64> = gaps
        .iter()
        .map(|g| circular_diff(phase(g.start_ns, period_ns), centre, period))
        .filter(|d| d.abs() < NEAR_NS)
        .collect();
    if (near.len() as f64) < PEAK_SHARE * gaps.len() as f64 {
        return None;
    }
    let offset = near.iter().sum::<f64>() / near.len() as f64;
    Some((centre + offset).rem_euclid(period))
}

fn phase(t_ns: u64, period_ns: u64) -> f64 {
    (t_ns % period_ns) as f64
}

/// `a - b` on the circle of `period`, in [-period/2, period/2).
fn circular_diff(a: f64, b: f64, period: f64) -> f64 {
    (a - b + period / 2.0).rem_euclid(period) - period / 2.0
}

/// Finds the periodic interrupt in `gaps` (sorted by start): the phase modulo `period_ns` at
/// which most short gaps fall, followed window by window and fitted with a straight line. None
/// when no window has such a phase (no periodic interrupt, or too few gaps).
pub fn find_tick(gaps: &[Gap], period_ns: u64) -> Option<Tick> {
    debug_assert!(gaps.is_sorted_by_key(|g| g.start_ns), "gaps out of order");
    let short: Vec<Gap> = gaps
        .iter()
        .copied()
        .filter(|g| g.len_ns < LONGEST_INTERRUPT_NS)
        .collect();
    let (first, last) = (short.first()?.start_ns, short.last()?.start_ns);
    let period = period_ns as f64;
    // (window centre s, unwrapped phase ns) per window with a peak.
    let mut track: Vec<(f64, f64)> = Vec::new();
    let mut i = 0;
    while i < short.len() {
        let w0 = short[i].start_ns;
        let j = i + short[i..].partition_point(|g| g.start_ns < w0 + WINDOW_NS);
        if let Some(mean) = peak_phase(&short[i..j], period_ns) {
            let t = ((w0 - first) as f64 + WINDOW_NS as f64 / 2.0) / 1e9;
            let unwrapped = match track.last() {
                Some(&(_, prev)) => prev + circular_diff(mean, prev.rem_euclid(period), period),
                None => mean,
            };
            track.push((t, unwrapped));
        }
        i = j;
    }
    if track.is_empty() {
        return None;
    }
    // Fit again on the tick's own gaps: in each period the one nearest the windows' line, so
    // that where another periodic source (every 4 ms here) passes the tick's phase, its gaps
    // are not counted as the tick's.
    let coarse = fit_line(&track);
    let near = |line: (f64, f64)| {
        // (period slot, t s, unwrapped phase ns, length us, distance to the line ns)
        let mut picked: Vec<(u64, f64, f64, f64, f64)> = Vec::new();
        for g in &short {
            let t = (g.start_ns - first) as f64 / 1e9;
            let expected = line.1 + line.0 * t;
            let d = circular_diff(phase(g.start_ns, period_ns), expected, period);
            if d.abs() >= NEAR_NS {
                continue;
            }
            let slot = g.start_ns / period_ns;
            let p = (slot, t, expected + d, g.len_ns as f64 / 1e3, d.abs());
            match picked.last_mut() {
                Some(last) if last.0 == slot => {
                    if p.4 < last.4 {
                        *last = p;
                    }
                }
                _ => picked.push(p),
            }
        }
        picked.into_iter().map(|(_, t, y, c, _)| (t, y, c))
    };
    let points: Vec<(f64, f64)> = near(coarse).map(|(t, y, _)| (t, y)).collect();
    if points.is_empty() {
        return None;
    }
    let (slope, intercept) = fit_line(&points);
    let mut costs: Vec<f64> = near((slope, intercept)).map(|(_, _, c)| c).collect();
    costs.sort_by(f64::total_cmp);
    let span_s = ((last - first) as f64 / 1e9).max(1e-9);
    Some(Tick {
        per_s: costs.len() as f64 / span_s,
        cost_us: *costs.get(costs.len() / 2)?,
        phase_us: intercept.rem_euclid(period) / 1e3,
        drift_us_per_s: slope / 1e3,
    })
}

/// Least squares `y = slope x + intercept` (slope 0 for a single point).
fn fit_line(p: &[(f64, f64)]) -> (f64, f64) {
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (slope, my - slope * mx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    const MS: u64 = 1_000_000;

    /// A tick of 7.6 us every ms starting at phase `phase_us`, drifting `drift` us/s, for
    /// `seconds`, beside a source every 4 ms at phase 600 us, 200 stray gaps a second at
    /// random phases and a few long preemptions.
    fn gaps(phase_us: f64, drift: f64, seconds: u64, seed: u64) -> Vec<Gap> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let t0 = 5_000 * MS;
        let mut g = Vec::new();
        for k in 0..seconds * 1000 {
            let t_s = k as f64 / 1e3;
            let ph = (phase_us + drift * t_s).rem_euclid(1e3);
            g.push(Gap {
                start_ns: t0 + k * MS + (ph * 1e3) as u64,
                len_ns: 7_600 + rng.random_range(0..400),
            });
            // A second periodic source, every 4 ms at a fixed phase.
            if k % 4 == 0 {
                g.push(Gap {
                    start_ns: t0 + k * MS + 600_000,
                    len_ns: 8_000,
                });
            }
            if k % 5 == 0 {
                g.push(Gap {
                    start_ns: t0 + k * MS + rng.random_range(0..MS),
                    len_ns: rng.random_range(2_000..4_000),
                });
            }
            if k % 700 == 0 {
                g.push(Gap {
                    start_ns: t0 + k * MS + rng.random_range(0..MS),
                    len_ns: 2_500_000,
                });
            }
        }
        g.sort_by_key(|x| x.start_ns);
        g
    }

    #[test]
    fn a_drifting_tick_is_found_with_its_phase_cost_and_drift() {
        // 610 and 605 pass the 4 ms source at 600.
        for (phase, drift) in [
            (448.0, -15.3),
            (20.0, -15.3),
            (700.0, 8.0),
            (500.0, 0.0),
            (610.0, -15.3),
            (605.0, 0.0),
        ] {
            let t = find_tick(&gaps(phase, drift, 4, 1), MS).expect("a tick");
            assert!((t.per_s - 1000.0).abs() < 30.0, "{phase} {drift}: {t:?}");
            assert!((t.cost_us - 7.8).abs() < 0.3, "{phase} {drift}: {t:?}");
            let dphase = circular_diff(t.phase_us, phase, 1e3);
            assert!(dphase.abs() < 3.0, "{phase} {drift}: {t:?}");
            assert!(
                (t.drift_us_per_s - drift).abs() < 0.5,
                "{phase} {drift}: {t:?}"
            );
        }
        // -15.3 us/s: once around the millisecond in 65 s.
        let t = find_tick(&gaps(448.0, -15.3, 4, 2), MS).unwrap();
        assert!((t.turn_s(MS) - 65.4).abs() < 3.0, "{t:?}");
    }

    #[test]
    fn gaps_at_random_phases_are_no_tick() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut g: Vec<Gap> = (0..4000)
            .map(|_| Gap {
                start_ns: rng.random_range(0..4_000 * MS),
                len_ns: 5_000,
            })
            .collect();
        g.sort_by_key(|x| x.start_ns);
        assert_eq!(find_tick(&g, MS), None);
        assert_eq!(find_tick(&[], MS), None);
    }
}
