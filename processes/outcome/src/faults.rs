//! Faults of a session as the sample streams show them, with what the payload and the cables
//! did meanwhile:
//! - **silent**: a service delivered no sample for more than [`SILENCE_NS`] of wall time
//!   (realtime only: in lockstep a stalled process stalls the whole chain). Its publisher is
//!   the faulty process; the detection latency is the time from its last sample to the first
//!   held output of one of its readers.
//! - **held**: a process's outputs carried `FLAG_STALE_INPUT` (it held on stale, missing or
//!   invalid inputs) for consecutive samples, once every stream has delivered (start-up, when
//!   the first samples are still on their way, is not a fault).
//!
//! Times: `from_s` is the simulated time of the first held sample (its tick, when the plant's
//! time step is known: the monitor may read a stream later than the others) or of the plant
//! state when a silence was noticed;
//! durations and latencies are wall time (publish stamps). Deviation: the payload's largest
//! distance (ground truth) from its hold path: from where it was when the episode began,
//! braked with the holds' smooth stop (`acts_model::braking`, peak deceleration
//! [`FaultTally::with_braking`], the shaping's `limits.acceleration_max`) along the velocity
//! it had to its stopping point, then there. A payload at rest holds where it was; one
//! cruising at 0.4 m/s may stop 0.25 m on at 0.5 m/s^2 without deviating. At most [`MAX_FAULTS`] episodes are kept; the rest are counted.
//! The launcher's restarts ([`crate::restarts`]) join them in the report, each with the
//! downtime of the silence around it.

use crate::restarts::Restarts;
use acts_shm_types::{FLAG_STALE_INPUT, Header, MAX_UAVS, PlantState};
use nalgebra::Vector3;
use serde_json::{Value, json};

/// A service silent for longer than this is a fault (10 periods of the 1 kHz loops).
pub const SILENCE_NS: u64 = 10_000_000;
/// Episodes kept in the report.
pub const MAX_FAULTS: usize = 256;

/// The sample streams, with their publishers and readers (topology order).
const STREAMS: [(&str, &str, &[&str]); 4] = [
    ("haptic_command", "haptic", &["generator"]),
    ("reference", "generator", &["controller"]),
    ("actuation", "controller", &["plant"]),
    (
        "plant_state",
        "plant",
        &["haptic", "generator", "controller"],
    ),
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Silent,
    Held,
}

#[derive(Debug, Clone)]
struct Episode {
    kind: Kind,
    process: &'static str,
    from_s: f64,
    start_ns: u64,
    end_ns: Option<u64>,
    detected_ns: Option<u64>,
    origin: Vector3<f64>,
    /// Payload velocity when the episode began.
    velocity: Vector3<f64>,
    max_deviation: f64,
    tension_min: f64,
    tension_max: f64,
}

impl Episode {
    fn json(&self, closed_at: u64) -> Value {
        let end = self.end_ns.unwrap_or(closed_at);
        json!({
            "process": self.process,
            "kind": match self.kind { Kind::Silent => "silent", Kind::Held => "held" },
            "from_s": self.from_s,
            "duration_ms": end.saturating_sub(self.start_ns) as f64 * 1e-6,
            "detection_latency_ms": self.detected_ns.map(|d| d.saturating_sub(self.start_ns) as f64 * 1e-6),
            "recovered": self.end_ns.is_some(),
            "max_payload_deviation_m": self.max_deviation,
            "tension_min_n": (self.tension_min <= self.tension_max).then_some(self.tension_min),
            "tension_max_n": (self.tension_min <= self.tension_max).then_some(self.tension_max),
        })
    }
}

#[derive(Debug, Clone)]
pub struct FaultTally {
    realtime: bool,
    last_ns: [Option<u64>; 4],
    silent: [Option<usize>; 4],
    held: [Option<usize>; 4],
    episodes: Vec<Episode>,
    dropped: u64,
    payload: Vector3<f64>,
    payload_velocity: Vector3<f64>,
    sim_time: f64,
    last_ns_seen: u64,
    /// Deceleration of the hold path (m/s^2; infinite: a dead stop).
    braking: f64,
    /// The plant's time step (s), if known: a sample's tick then dates it.
    dt: Option<f64>,
}

/// Where a payload at `p0` moving at `v0` is `t` s into a stop at peak deceleration `a`
/// (infinite: where it was).
fn braking_path(p0: &Vector3<f64>, v0: &Vector3<f64>, a: f64, t: f64) -> Vector3<f64> {
    if !a.is_finite() {
        return *p0;
    }
    acts_model::braking::brake_along(p0, v0, a, t).0
}

fn stream_of(name: &str) -> Option<usize> {
    STREAMS.iter().position(|s| s.0 == name)
}

impl FaultTally {
    pub fn new(realtime: bool) -> Self {
        Self {
            realtime,
            last_ns: [None; 4],
            silent: [None; 4],
            held: [None; 4],
            episodes: Vec::new(),
            dropped: 0,
            payload: Vector3::zeros(),
            payload_velocity: Vector3::zeros(),
            sim_time: 0.0,
            last_ns_seen: 0,
            braking: f64::INFINITY,
            dt: None,
        }
    }

    /// Dates held episodes by their first sample's tick, `dt` s each (> 0).
    pub fn with_dt(mut self, dt: f64) -> Self {
        if dt > 0.0 && dt.is_finite() {
            self.dt = Some(dt);
        }
        self
    }

    /// Measures deviations from a hold path that brakes at `a` m/s^2 (> 0; otherwise from
    /// where the payload was).
    pub fn with_braking(mut self, a: f64) -> Self {
        if a > 0.0 {
            self.braking = a;
        }
        self
    }

    fn open(
        &mut self,
        kind: Kind,
        process: &'static str,
        start_ns: u64,
        from_s: f64,
    ) -> Option<usize> {
        if self.episodes.len() >= MAX_FAULTS {
            self.dropped += 1;
            return None;
        }
        self.episodes.push(Episode {
            kind,
            process,
            from_s,
            start_ns,
            end_ns: None,
            detected_ns: None,
            origin: self.payload,
            velocity: self.payload_velocity,
            max_deviation: 0.0,
            tension_min: f64::INFINITY,
            tension_max: f64::NEG_INFINITY,
        });
        Some(self.episodes.len() - 1)
    }

    /// A sample of stream `name` (its header as published).
    pub fn on_sample(&mut self, name: &str, h: &Header) {
        let Some(k) = stream_of(name) else { return };
        let (_, publisher, _) = STREAMS[k];
        self.last_ns_seen = self.last_ns_seen.max(h.publish_ns);
        // A silence ends with the next sample.
        if let Some(e) = self.silent[k].take() {
            self.episodes[e].end_ns = Some(h.publish_ns);
        }
        self.last_ns[k] = Some(h.publish_ns);
        // Start-up (some stream has not spoken yet) is not a fault.
        let started = self.last_ns.iter().all(Option::is_some);
        let held = started && h.flags & FLAG_STALE_INPUT != 0;
        match (held, self.held[k]) {
            (true, None) => {
                let from_s = self.dt.map_or(self.sim_time, |dt| h.tick as f64 * dt);
                self.held[k] = self.open(Kind::Held, publisher, h.publish_ns, from_s);
                // The first held output of a reader detects its silent inputs.
                for (j, s) in STREAMS.iter().enumerate() {
                    if s.2.contains(&publisher)
                        && let Some(e) = self.silent[j]
                        && self.episodes[e].detected_ns.is_none()
                    {
                        self.episodes[e].detected_ns = Some(h.publish_ns);
                    }
                }
            }
            (false, Some(e)) => {
                self.episodes[e].end_ns = Some(h.publish_ns);
                self.held[k] = None;
            }
            _ => {}
        }
    }

    /// A plant state: looks for silent streams and follows the payload and the cables.
    pub fn on_state(&mut self, h: &Header, st: &PlantState) {
        let m = (st.count as usize).min(MAX_UAVS);
        self.payload = Vector3::from(st.truth.payload_position);
        self.payload_velocity = Vector3::from(st.truth.payload_velocity);
        self.sim_time = st.time_s;
        if self.realtime {
            for k in 0..STREAMS.len() {
                if let Some(last) = self.last_ns[k]
                    && self.silent[k].is_none()
                    && h.publish_ns.saturating_sub(last) > SILENCE_NS
                {
                    self.silent[k] = self.open(Kind::Silent, STREAMS[k].1, last, self.sim_time);
                    // A reader may have held before the silence counted as one.
                    let readers = STREAMS[k].2;
                    let first_hold = STREAMS
                        .iter()
                        .zip(&self.held)
                        .filter(|(s, _)| readers.contains(&s.1))
                        .filter_map(|(_, e)| e.map(|e| self.episodes[e].start_ns))
                        .filter(|&t| t >= last)
                        .min();
                    if let Some(e) = self.silent[k] {
                        self.episodes[e].detected_ns = first_hold;
                    }
                }
            }
        }
        let tensions = &st.truth.tension[..m];
        for e in self.episodes.iter_mut().filter(|e| e.end_ns.is_none()) {
            let hold = braking_path(&e.origin, &e.velocity, self.braking, st.time_s - e.from_s);
            e.max_deviation = e.max_deviation.max((self.payload - hold).norm());
            for &t in tensions {
                e.tension_min = e.tension_min.min(t);
                e.tension_max = e.tension_max.max(t);
            }
        }
    }

    /// How long `process`'s output was silent around `at_ns` (CLOCK_MONOTONIC), until it
    /// published again: the downtime of a restart. None when no recovered silence holds it.
    pub fn downtime_ms(&self, process: &str, at_ns: u64) -> Option<f64> {
        self.episodes
            .iter()
            .filter(|e| e.kind == Kind::Silent && e.process == process)
            .find_map(|e| {
                let end = e.end_ns?;
                (e.start_ns <= at_ns && at_ns <= end)
                    .then(|| end.saturating_sub(e.start_ns) as f64 * 1e-6)
            })
    }

    /// The report's `faults` section, with the launcher's restarts.
    pub fn json(&self, restarts: &Restarts) -> Value {
        let (listed, counts, skipped) = restarts.json(|p, at| self.downtime_ms(p, at));
        json!({
            "episodes": self.episodes.iter().map(|e| e.json(self.last_ns_seen)).collect::<Vec<_>>(),
            "not_listed": self.dropped,
            "restarts": listed,
            "restart_counts": counts,
            "restart_lines_skipped": skipped,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(publish_ms: u64, stale: bool) -> Header {
        Header {
            publish_ns: publish_ms * 1_000_000,
            flags: if stale { FLAG_STALE_INPUT } else { 0 },
            ..Default::default()
        }
    }

    fn state(x: f64, t: f64) -> PlantState {
        let mut s = PlantState {
            count: 2,
            ..Default::default()
        };
        s.truth.payload_position = [x, 0.0, 0.0];
        s.truth.tension[..2].copy_from_slice(&[t, t + 1.0]);
        s
    }

    /// The generator falls silent at 10 ms; the controller holds from 13 ms; both end at 60 ms.
    #[test]
    fn a_silent_generator_is_detected_by_the_controller_holding() {
        let mut f = FaultTally::new(true);
        f.on_sample("haptic_command", &header(9, false));
        f.on_sample("plant_state", &header(9, false));
        f.on_sample("reference", &header(10, false));
        f.on_sample("actuation", &header(11, false));
        for ms in 12..60 {
            f.on_sample("haptic_command", &header(ms, false));
            f.on_sample("plant_state", &header(ms, false));
            f.on_sample("actuation", &header(ms, ms >= 13));
            let x = if ms < 30 { 0.0 } else { 0.02 };
            f.on_state(&header(ms, false), &state(x, 2.0));
        }
        f.on_sample("reference", &header(60, false));
        f.on_sample("actuation", &header(61, false));
        let j = f.json(&Restarts::default());
        let e = &j["episodes"];
        // A restart noticed inside the silence gets its downtime; one outside it none.
        assert_eq!(f.downtime_ms("generator", 30_000_000), Some(50.0));
        assert_eq!(f.downtime_ms("generator", 5_000_000), None);
        assert_eq!(f.downtime_ms("controller", 30_000_000), None);
        let silent = e
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["kind"] == "silent")
            .unwrap();
        assert_eq!(silent["process"], "generator");
        assert_eq!(silent["duration_ms"], 50.0);
        assert_eq!(silent["detection_latency_ms"], 3.0);
        assert_eq!(silent["recovered"], true);
        assert_eq!(silent["max_payload_deviation_m"], 0.02);
        assert_eq!(silent["tension_min_n"], 2.0);
        assert_eq!(silent["tension_max_n"], 3.0);
        let held = e
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["kind"] == "held")
            .unwrap();
        assert_eq!(held["process"], "controller");
        assert_eq!(held["duration_ms"], 48.0);
    }

    /// The monitor reads its streams one after another: a held sample of tick 3000 read after
    /// the plant states up to 3.029 s began at 3.000 s, not when it was read.
    #[test]
    fn a_held_episode_is_dated_by_its_first_sample_not_by_when_it_was_read() {
        for (dt, from) in [(Some(1e-3), 3.0), (None, 3.029)] {
            let mut f = FaultTally::new(false);
            if let Some(dt) = dt {
                f = f.with_dt(dt);
            }
            for s in ["haptic_command", "actuation", "plant_state", "reference"] {
                f.on_sample(s, &header(0, false));
            }
            let mut st = state(0.0, 2.0);
            st.time_s = 3.029;
            f.on_state(&header(3029, false), &st);
            let held = Header {
                tick: 3000,
                ..header(3000, true)
            };
            f.on_sample("reference", &held);
            let j = f.json(&Restarts::default());
            let e = &j["episodes"][0];
            assert_eq!(e["kind"], "held");
            assert!((e["from_s"].as_f64().unwrap() - from).abs() < 1e-9, "{e}");
        }
    }

    #[test]
    fn a_cruising_payload_is_judged_against_its_braking_path() {
        // Held from t = 1 s while moving at 0.4 m/s; a 0.5 m/s^2 stop ends pi 0.4^2 / 2 =
        // 0.25 m on, after 0.4 pi s.
        let mut f = FaultTally::new(false).with_braking(0.5);
        for s in ["haptic_command", "actuation", "plant_state"] {
            f.on_sample(s, &header(0, false));
        }
        let st = |x: f64, v: f64, t: f64| {
            let mut s = state(x, 2.0);
            s.truth.payload_velocity = [v, 0.0, 0.0];
            s.time_s = t;
            s
        };
        f.on_state(&header(1, false), &st(0.0, 0.4, 1.0));
        f.on_sample("reference", &header(2, true));
        // It stops where the braking says: no deviation to speak of.
        let big_t = 0.4 * std::f64::consts::PI;
        for k in 0..=20 {
            let t = k as f64 * 0.1;
            let tb = t.min(big_t);
            let ph = std::f64::consts::PI * tb / big_t;
            let x = 0.2 * (tb + big_t / std::f64::consts::PI * ph.sin());
            f.on_state(
                &header(3 + k, false),
                &st(x, 0.2 * (1.0 + ph.cos()), 1.0 + t),
            );
        }
        let d = f.json(&Restarts::default())["episodes"][0]["max_payload_deviation_m"]
            .as_f64()
            .unwrap();
        assert!(d < 1e-9, "deviation {d} m");
        // Judged as a dead stop, a motion that ends 0.16 m on is 0.16 m off.
        let mut g = FaultTally::new(false);
        for s in ["haptic_command", "actuation", "plant_state"] {
            g.on_sample(s, &header(0, false));
        }
        g.on_state(&header(1, false), &st(0.0, 0.4, 1.0));
        g.on_sample("reference", &header(2, true));
        g.on_state(&header(3, false), &st(0.16, 0.0, 2.0));
        let d = g.json(&Restarts::default())["episodes"][0]["max_payload_deviation_m"]
            .as_f64()
            .unwrap();
        assert!((d - 0.16).abs() < 1e-9, "deviation {d} m");
    }

    #[test]
    fn lockstep_reports_holds_but_no_silences() {
        let mut f = FaultTally::new(false);
        for s in ["haptic_command", "actuation", "plant_state"] {
            f.on_sample(s, &header(0, false));
        }
        f.on_sample("reference", &header(0, false));
        f.on_state(&header(1000, false), &state(0.0, 2.0));
        assert!(
            f.json(&Restarts::default())["episodes"]
                .as_array()
                .unwrap()
                .is_empty()
        );
        f.on_sample("reference", &header(1001, true));
        assert_eq!(f.json(&Restarts::default())["episodes"][0]["kind"], "held");
    }

    #[test]
    fn holds_before_every_stream_spoke_are_start_up() {
        let mut f = FaultTally::new(true);
        f.on_sample("actuation", &header(0, true));
        f.on_sample("actuation", &header(1, false));
        assert!(
            f.json(&Restarts::default())["episodes"]
                .as_array()
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn episodes_are_bounded() {
        let mut f = FaultTally::new(false);
        for s in ["haptic_command", "actuation", "plant_state"] {
            f.on_sample(s, &header(0, false));
        }
        for i in 0..(MAX_FAULTS as u64 + 10) {
            f.on_sample("reference", &header(2 * i, true));
            f.on_sample("reference", &header(2 * i + 1, false));
        }
        let j = f.json(&Restarts::default());
        assert_eq!(j["episodes"].as_array().unwrap().len(), MAX_FAULTS);
        assert_eq!(j["not_listed"], 10);
    }
}
