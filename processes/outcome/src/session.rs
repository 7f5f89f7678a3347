//! What the monitor tallies from the sample streams of a session: sequence gaps, the processes'
//! statistics snapshots, the largest infeasible-tension count, the [`Outcome`] and the faults
//! ([`FaultTally`]).
//!
//! Pure and order-preserving: the monitor feeds it live, `acts-report` feeds it the same
//! samples from the recording in the order they were recorded, and both get the same report.

use crate::faults::FaultTally;
use crate::outcome::Outcome;
use acts_config::Config;
use acts_shm_types::{
    Actuation, CycleStats, HapticCommand, Header, PlantState, Reference, Validate,
};
use std::collections::BTreeMap;

/// Counts samples and the ones lost in transit (gaps in the publisher's sequence).
#[derive(Debug, Default, Clone)]
pub struct SeqTrack {
    pub seen: u64,
    pub lost: u64,
    /// Samples refused by validation (as the processes refuse them): not in the outcome.
    pub invalid: u64,
    last: Option<u64>,
}

impl SeqTrack {
    pub fn see(&mut self, h: &Header) {
        self.seen += 1;
        if let Some(l) = self.last
            && h.seq > l.saturating_add(1)
        {
            self.lost += h.seq - l - 1;
        }
        self.last = Some(h.seq);
    }
}

#[derive(Debug, Clone)]
pub struct SessionTally {
    pub outcome: Outcome,
    /// Last snapshot of each process marked final.
    pub finals: BTreeMap<String, CycleStats>,
    latest: BTreeMap<String, CycleStats>,
    tracks: BTreeMap<&'static str, SeqTrack>,
    pub infeasible: u64,
    /// Simulated time of the latest plant state (s).
    pub sim_time: f64,
    pub faults: FaultTally,
    /// Publish stamps (ns) of the first and the latest valid plant state, and how many.
    states_ns: Option<(u64, u64, u64)>,
}

impl SessionTally {
    /// `realtime`: the session ran on the wall clock (silences are faults only then).
    pub fn new(cfg: &Config, realtime: bool) -> Self {
        Self {
            outcome: Outcome::new(cfg),
            finals: BTreeMap::new(),
            latest: BTreeMap::new(),
            tracks: BTreeMap::new(),
            infeasible: 0,
            sim_time: 0.0,
            faults: FaultTally::new(realtime)
                .with_braking(cfg.limits.acceleration_max)
                .with_dt(cfg.plant.dt),
            states_ns: None,
        }
    }

    /// Wall time per plant tick (us): from the first plant state's publish stamp to the
    /// latest's, over the ticks between. In lockstep the pace of the whole chain.
    pub fn tick_wall_us(&self) -> Option<f64> {
        let (first, last, n) = self.states_ns?;
        (n > 1).then(|| last.saturating_sub(first) as f64 / (n - 1) as f64 / 1e3)
    }

    /// Counts a sample of `stream`; whether it is valid (an invalid one is counted, and its
    /// header still tells the faults what its publisher did, but its contents are not used).
    fn see(&mut self, stream: &'static str, h: &Header, valid: bool) -> bool {
        let t = self.tracks.entry(stream).or_default();
        t.see(h);
        if !valid {
            t.invalid += 1;
        }
        self.faults.on_sample(stream, h);
        valid
    }

    pub fn on_state(&mut self, h: &Header, st: &PlantState) {
        if self.see("plant_state", h, st.validate().is_ok()) {
            self.outcome.on_state(h.tick, st);
            self.sim_time = st.time_s;
            let (first, _, n) = self.states_ns.unwrap_or((h.publish_ns, 0, 0));
            self.states_ns = Some((first, h.publish_ns, n + 1));
            self.faults.on_state(h, st);
        }
    }

    pub fn on_reference(&mut self, h: &Header, r: &Reference) {
        if self.see("reference", h, r.validate().is_ok()) {
            self.outcome.on_reference(h.tick, r);
        }
    }

    pub fn on_command(&mut self, h: &Header, c: &HapticCommand) {
        if self.see("haptic_command", h, c.validate().is_ok()) {
            self.outcome.on_command(h.tick, c);
        }
    }

    pub fn on_actuation(&mut self, h: &Header, a: &Actuation) {
        if self.see("actuation", h, a.validate().is_ok()) {
            self.infeasible = self.infeasible.max(a.infeasible_count);
        }
    }

    pub fn on_stats(&mut self, process: &str, st: &CycleStats) {
        self.latest.insert(process.to_string(), *st);
        if st.final_ != 0 {
            self.finals.insert(process.to_string(), *st);
        }
    }

    /// Closes the outcome; processes that never sent a final snapshot keep their last periodic
    /// one. Returns the statistics per process and the sample counts (`<stream>` and
    /// `<stream>_lost`).
    pub fn finish(&mut self) -> (BTreeMap<String, CycleStats>, BTreeMap<String, u64>) {
        self.outcome.finish();
        let mut stats = self.finals.clone();
        for (k, v) in &self.latest {
            stats.entry(k.clone()).or_insert(*v);
        }
        let samples = self
            .tracks
            .iter()
            .flat_map(|(k, t)| {
                [
                    (k.to_string(), t.seen),
                    (format!("{k}_lost"), t.lost),
                    (format!("{k}_invalid"), t.invalid),
                ]
            })
            .collect();
        (stats, samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_in_the_sequence_count_as_lost() {
        let mut t = SeqTrack::default();
        for seq in [0, 1, 2, 5, 6, 10] {
            t.see(&Header {
                seq,
                ..Default::default()
            });
        }
        assert_eq!(t.seen, 6);
        assert_eq!(t.lost, 2 + 3);
    }

    #[test]
    fn invalid_samples_are_counted_but_not_judged() {
        let mut s = SessionTally::new(&Config::default(), false);
        let good = PlantState {
            count: 8,
            ..Default::default()
        };
        let mut bad = good;
        bad.truth.tension[0] = -1.7e308;
        s.on_state(&Header::default(), &good);
        s.on_state(
            &Header {
                seq: 1,
                ..Default::default()
            },
            &bad,
        );
        let (_, samples) = s.finish();
        assert_eq!(samples["plant_state"], 2);
        assert_eq!(samples["plant_state_invalid"], 1);
        assert!(s.outcome.tension_min_n >= 0.0 || s.outcome.tension_min_n.is_infinite());
    }

    #[test]
    fn out_of_range_samples_do_not_panic() {
        let mut s = SessionTally::new(&Config::default(), false);
        let h = |seq| Header {
            seq,
            tick: u64::MAX,
            ..Default::default()
        };
        let st = PlantState {
            count: u32::MAX,
            ..Default::default()
        };
        s.on_state(&h(u64::MAX), &st);
        s.on_state(&h(0), &st);
        s.on_state(&h(u64::MAX), &st);
        let (_, samples) = s.finish();
        assert_eq!(samples["plant_state"], 3);
    }

    #[test]
    fn final_snapshot_wins_and_periodic_ones_fill_in() {
        let mut s = SessionTally::new(&Config::default(), false);
        let snap = |cycles, fin| CycleStats {
            cycles,
            final_: fin,
            ..Default::default()
        };
        s.on_stats("plant", &snap(100, 0));
        s.on_stats("plant", &snap(200, 1));
        s.on_stats("plant", &snap(300, 0)); // after the final one: ignored
        s.on_stats("haptic", &snap(50, 0));
        s.on_actuation(
            &Header::default(),
            &Actuation {
                count: 8,
                infeasible_count: 4,
                ..Default::default()
            },
        );
        let (stats, samples) = s.finish();
        assert_eq!(stats["plant"].cycles, 200);
        assert_eq!(stats["haptic"].cycles, 50);
        assert_eq!(samples["actuation"], 1);
        assert_eq!(samples["actuation_lost"], 0);
        assert_eq!(s.infeasible, 4);
    }
}
