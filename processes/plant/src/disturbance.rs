//! Disturbance schedule of section 5.2 (pure: no state, no clock).
//!
//! An event is a force (world frame, N, applied at the centre of mass) or a torque (world
//! frame, N m) on the payload, on every UAV or on one UAV, active on [start, end) (s), with a
//! profile `s(t)` times its `amplitude`:
//! - step: 1;
//! - ramp: `min(1, (t - start) / rise)`, then held;
//! - sinusoid: `sin(omega (t - start) + phase)` (omega in rad/s, phase in rad);
//! - gust: the "1 - cosine" gust of aircraft loads, `(1 - cos(2 pi (t - start) / (end -
//!   start))) / 2`: from zero to the amplitude at mid-event and back, smooth at both ends.
//!
//! Overlapping events add.
//!
//! [`DisturbanceSchedule::paper_d1_d4`] builds the paper's sequence: D1 a 5 N step along +X on
//! the payload; D2 the same plus a 2 N step along +X on every UAV; D3 two 2 N sinusoids along X
//! and Y on the payload; D4 the same (new draws) plus two 1 N sinusoids along X and Y on each
//! UAV. Each sinusoid draws omega ~ U[0.5, 1.5] rad/s and phase ~ U[-pi, pi] from a seeded
//! ChaCha8, so that payload and UAVs are not coordinated. Phases are separated by quiet gaps.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::check::{check_finite, check_nonneg, check_pos, check_vec_finite};
use crate::error::PlantError;
use crate::inputs::ExternalForces;
use acts_shm_types::MAX_UAVS;

/// What a disturbance event pushes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The payload.
    Payload,
    /// Every one of the m UAVs (the same force on each).
    AllUavs,
    /// One UAV (0-based).
    Uav(usize),
}

/// What an event applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Quantity {
    /// A force at the centre of mass (N).
    #[default]
    Force,
    /// A torque (N m).
    Torque,
}

/// Time profile of an event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// Constant amplitude.
    Step,
    /// Linear from zero to the amplitude over `rise` (s), then held.
    Ramp {
        /// Rise time (s), > 0.
        rise: f64,
    },
    /// `(1 - cos(2 pi (t - start) / (end - start))) / 2`: zero at both ends, the amplitude at
    /// mid-event.
    Gust,
    /// amplitude * sin(omega (t - start) + phase).
    Sinusoid {
        /// Angular frequency (rad/s).
        omega: f64,
        /// Phase at the event start (rad).
        phase: f64,
    },
}

/// One disturbance event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// What it pushes.
    pub target: Target,
    /// Force or torque.
    pub quantity: Quantity,
    /// Step or sinusoid.
    pub profile: Profile,
    /// Force amplitude vector (N, world).
    pub amplitude: Vector3<f64>,
    /// First active time (s), inclusive.
    pub start: f64,
    /// End time (s), exclusive.
    pub end: f64,
}

impl Event {
    /// Force of this event at time t (zero outside [start, end)).
    pub fn force_at(&self, t: f64) -> Vector3<f64> {
        if !(t >= self.start && t < self.end) {
            return Vector3::zeros();
        }
        let s = match self.profile {
            Profile::Step => 1.0,
            Profile::Ramp { rise } => ((t - self.start) / rise).min(1.0),
            Profile::Gust => {
                let len = self.end - self.start;
                0.5 * (1.0 - (std::f64::consts::TAU * (t - self.start) / len).cos())
            }
            Profile::Sinusoid { omega, phase } => (omega * (t - self.start) + phase).sin(),
        };
        self.amplitude * s
    }
}

/// Parameters of the paper's D1-D4 sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperScheduleParams {
    /// Quiet time before D1 (s). Default 5 s.
    pub start: f64,
    /// Duration of each phase D1..D4 (s). Default 10 s.
    pub phase_duration: f64,
    /// Quiet gap between phases (s). Default 5 s (section 5.2).
    pub gap: f64,
    /// Seed of the frequency / phase draws.
    pub seed: u64,
    /// Range of the angular frequencies (rad/s). Default [0.5, 1.5].
    pub omega_range: (f64, f64),
}

impl Default for PaperScheduleParams {
    fn default() -> Self {
        Self {
            start: 5.0,
            phase_duration: 10.0,
            gap: 5.0,
            seed: 0,
            omega_range: (0.5, 1.5),
        }
    }
}

/// A list of events for m UAVs.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceSchedule {
    m: usize,
    events: Vec<Event>,
    phases: Vec<(f64, f64)>,
}

impl DisturbanceSchedule {
    /// Validates the events (finite numbers, end >= start, omega >= 0, UAV index < m).
    pub fn new(m: usize, events: Vec<Event>) -> Result<Self, PlantError> {
        if !(1..=MAX_UAVS).contains(&m) {
            return Err(PlantError::param("disturbance.m", m, "in 1..=16"));
        }
        for (i, e) in events.iter().enumerate() {
            let f = |s: &str| format!("disturbance.events[{i}].{s}");
            check_vec_finite(&f("amplitude"), &e.amplitude)?;
            check_finite(&f("start"), e.start)?;
            check_finite(&f("end"), e.end)?;
            if e.end < e.start {
                return Err(PlantError::param(f("end"), e.end, ">= start"));
            }
            match e.profile {
                Profile::Sinusoid { omega, phase } => {
                    check_nonneg(&f("omega"), omega)?;
                    check_finite(&f("phase"), phase)?;
                }
                Profile::Ramp { rise } => check_pos(&f("rise"), rise)?,
                Profile::Gust | Profile::Step => {}
            }
            if let Target::Uav(k) = e.target
                && k >= m
            {
                return Err(PlantError::IndexOutOfRange {
                    what: "disturbance target UAV",
                    index: k,
                    count: m,
                });
            }
        }
        Ok(Self {
            m,
            events,
            phases: Vec::new(),
        })
    }

    /// No disturbance at all.
    pub fn empty(m: usize) -> Result<Self, PlantError> {
        Self::new(m, Vec::new())
    }

    /// The paper's D1-D4 sequence (section 5.2) for m UAVs. Phase k (0-based) is active on
    /// [start + k (duration + gap), start + k (duration + gap) + duration). Draw order from the
    /// seed: D3 payload X then Y, D4 payload X then Y, then D4 UAV i X then Y for i = 0..m; each
    /// draw is omega then phase.
    pub fn paper_d1_d4(m: usize, p: &PaperScheduleParams) -> Result<Self, PlantError> {
        check_nonneg("disturbance.start", p.start)?;
        check_pos("disturbance.phase_duration", p.phase_duration)?;
        check_nonneg("disturbance.gap", p.gap)?;
        let (lo, hi) = p.omega_range;
        check_nonneg("disturbance.omega_range.0", lo)?;
        check_finite("disturbance.omega_range.1", hi)?;
        if hi < lo {
            return Err(PlantError::param(
                "disturbance.omega_range.1",
                hi,
                ">= omega_range.0",
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        let sin = |rng: &mut ChaCha8Rng| Profile::Sinusoid {
            omega: rng.random_range(lo..=hi),
            phase: rng.random_range(-core::f64::consts::PI..=core::f64::consts::PI),
        };
        let phases: Vec<(f64, f64)> = (0..4)
            .map(|k| {
                let s = p.start + k as f64 * (p.phase_duration + p.gap);
                (s, s + p.phase_duration)
            })
            .collect();
        let ev = |target, profile, amplitude, (start, end): (f64, f64)| Event {
            target,
            quantity: Quantity::Force,
            profile,
            amplitude,
            start,
            end,
        };
        let x = Vector3::x();
        let y = Vector3::y();
        let mut events = vec![
            // D1
            ev(Target::Payload, Profile::Step, 5.0 * x, phases[0]),
            // D2
            ev(Target::Payload, Profile::Step, 5.0 * x, phases[1]),
            ev(Target::AllUavs, Profile::Step, 2.0 * x, phases[1]),
        ];
        // D3
        events.push(ev(Target::Payload, sin(&mut rng), 2.0 * x, phases[2]));
        events.push(ev(Target::Payload, sin(&mut rng), 2.0 * y, phases[2]));
        // D4
        events.push(ev(Target::Payload, sin(&mut rng), 2.0 * x, phases[3]));
        events.push(ev(Target::Payload, sin(&mut rng), 2.0 * y, phases[3]));
        for i in 0..m.min(MAX_UAVS) {
            events.push(ev(Target::Uav(i), sin(&mut rng), x, phases[3]));
            events.push(ev(Target::Uav(i), sin(&mut rng), y, phases[3]));
        }
        let mut s = Self::new(m, events)?;
        s.phases = phases;
        Ok(s)
    }

    /// Number of UAVs m.
    pub fn m(&self) -> usize {
        self.m
    }

    /// The events.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Activity windows [start, end) of the named phases (D1..D4 for `paper_d1_d4`, empty for a
    /// schedule built from a list).
    pub fn phases(&self) -> &[(f64, f64)] {
        &self.phases
    }

    /// Time after which no event is active (s); 0 without events.
    pub fn end_time(&self) -> f64 {
        self.events.iter().map(|e| e.end).fold(0.0, f64::max)
    }

    /// These events followed by `more` (a preset and the config's own list).
    pub fn with(mut self, more: Vec<Event>) -> Result<Self, PlantError> {
        let phases = std::mem::take(&mut self.phases);
        self.events.extend(more);
        let mut s = Self::new(self.m, self.events)?;
        s.phases = phases;
        Ok(s)
    }

    /// Forces and torques at time t on the payload and the first m UAVs. No allocation.
    pub fn forces_at(&self, t: f64) -> ExternalForces {
        let mut f = ExternalForces::zero();
        for e in &self.events {
            let v = e.force_at(t);
            let (payload, uav) = match e.quantity {
                Quantity::Force => (&mut f.payload, &mut f.uav),
                Quantity::Torque => (&mut f.payload_torque, &mut f.uav_torque),
            };
            match e.target {
                Target::Payload => *payload += v,
                Target::AllUavs => {
                    for u in uav.iter_mut().take(self.m) {
                        *u += v;
                    }
                }
                Target::Uav(i) => uav[i] += v,
            }
        }
        f
    }
}
