//! Fault injection, for tests and fault campaigns: corrupts a sample the way a faulty process
//! would before it is published, so that every consumer's validation and hold are exercised
//! on the real services.
//!
//! - [`Injection::Nan`]: one number the consumer cannot do without becomes NaN.
//! - [`Injection::Garbage`]: every number and count of the sample becomes random bits (a
//!   seeded xorshift, so a campaign is repeatable), as from a stray write into shared memory.

/// How a sample is corrupted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Injection {
    Nan,
    Garbage,
}

/// A sample type that can be corrupted on purpose.
pub trait Inject {
    /// Corrupts `self`; `seed` is the random state (advanced; never left at 0).
    fn inject(&mut self, kind: Injection, seed: &mut u64);
}

/// xorshift64: random bits, enough to stand for garbage.
fn next(seed: &mut u64) -> u64 {
    let mut x = if *seed == 0 {
        0x9E37_79B9_7F4A_7C15
    } else {
        *seed
    };
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    *seed = x;
    x
}

fn bits(v: &mut [f64], seed: &mut u64) {
    for x in v {
        *x = f64::from_bits(next(seed));
    }
}

fn bits_each<const N: usize>(v: &mut [[f64; N]], seed: &mut u64) {
    for e in v {
        bits(e, seed);
    }
}

fn word(seed: &mut u64) -> u32 {
    (next(seed) >> 32) as u32
}

impl Inject for crate::HapticCommand {
    fn inject(&mut self, kind: Injection, seed: &mut u64) {
        match kind {
            Injection::Nan => self.velocity[0] = f64::NAN,
            Injection::Garbage => {
                bits(&mut self.velocity, seed);
                bits(&mut self.rpy_rate, seed);
                bits(core::slice::from_mut(&mut self.elevation_rate), seed);
                bits(&mut self.feedback_force, seed);
                bits(&mut self.feedback_force_world, seed);
                self.mode = word(seed);
                self.buttons = word(seed);
                self.device_ok = word(seed);
            }
        }
    }
}

impl Inject for crate::Reference {
    fn inject(&mut self, kind: Injection, seed: &mut u64) {
        match kind {
            Injection::Nan => self.position[0] = f64::NAN,
            Injection::Garbage => {
                self.count = word(seed);
                bits(&mut self.position, seed);
                bits(&mut self.rpy, seed);
                bits(&mut self.velocity, seed);
                bits(&mut self.angular_velocity, seed);
                bits(&mut self.acceleration, seed);
                bits(&mut self.angular_acceleration, seed);
                bits_each(&mut self.anchor, seed);
                bits_each(&mut self.anchor_velocity, seed);
                bits_each(&mut self.anchor_acceleration, seed);
                bits_each(&mut self.cable_direction, seed);
            }
        }
    }
}

impl Inject for crate::Actuation {
    fn inject(&mut self, kind: Injection, seed: &mut u64) {
        match kind {
            Injection::Nan => self.thrust[0] = f64::NAN,
            Injection::Garbage => {
                self.count = word(seed);
                self.tension_feasible = word(seed);
                self.holding = word(seed);
                bits(&mut self.tracked.position, seed);
                bits(&mut self.tracked.rpy, seed);
                bits(&mut self.tracked.velocity, seed);
                bits(&mut self.tracked.angular_velocity, seed);
                bits(&mut self.tracked.acceleration, seed);
                bits(&mut self.tracked.angular_acceleration, seed);
                bits(&mut self.thrust, seed);
                bits_each(&mut self.torque, seed);
                bits(&mut self.tension_ref, seed);
                bits(&mut self.wrench_ref, seed);
            }
        }
    }
}

fn system(s: &mut crate::SystemState, seed: &mut u64) {
    bits(&mut s.payload_position, seed);
    bits(&mut s.payload_orientation, seed);
    bits(&mut s.payload_velocity, seed);
    bits(&mut s.payload_angular_velocity, seed);
    bits_each(&mut s.uav_position, seed);
    bits_each(&mut s.uav_orientation, seed);
    bits_each(&mut s.uav_velocity, seed);
    bits_each(&mut s.uav_angular_velocity, seed);
    bits(&mut s.tension, seed);
}

impl Inject for crate::PlantState {
    fn inject(&mut self, kind: Injection, seed: &mut u64) {
        match kind {
            Injection::Nan => self.measured.payload_position[0] = f64::NAN,
            Injection::Garbage => {
                self.count = word(seed);
                bits(core::slice::from_mut(&mut self.time_s), seed);
                system(&mut self.measured, seed);
                system(&mut self.truth, seed);
            }
        }
    }
}

impl Inject for crate::CycleStats {
    /// Statistics are not a control input: left as they are.
    fn inject(&mut self, _: Injection, _: &mut u64) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Actuation, HapticCommand, PlantState, Reference, Validate};

    fn valid<T: Default + Validate>(fill: impl FnOnce(&mut T)) -> T {
        let mut t = T::default();
        fill(&mut t);
        assert!(t.validate().is_ok());
        t
    }

    /// Every injected sample is refused by the consumer's validation, for many seeds.
    #[test]
    fn every_injected_sample_is_refused() {
        for s0 in 1..500u64 {
            for kind in [Injection::Nan, Injection::Garbage] {
                let mut seed = s0;
                let mut c = valid::<HapticCommand>(|_| {});
                c.inject(kind, &mut seed);
                assert!(c.validate().is_err(), "{kind:?} seed {s0}: {c:?}");
                let mut r = valid::<Reference>(|r| r.count = 8);
                r.inject(kind, &mut seed);
                assert!(r.validate().is_err(), "{kind:?} seed {s0}");
                let mut a = valid::<Actuation>(|a| a.count = 8);
                a.inject(kind, &mut seed);
                assert!(a.validate().is_err(), "{kind:?} seed {s0}");
                let mut p = valid::<PlantState>(|p| p.count = 8);
                p.inject(kind, &mut seed);
                assert!(p.validate().is_err(), "{kind:?} seed {s0}");
            }
        }
    }

    #[test]
    fn garbage_is_repeatable_per_seed() {
        let (mut a, mut b) = (Actuation::default(), Actuation::default());
        let (mut s1, mut s2) = (42, 42);
        a.inject(Injection::Garbage, &mut s1);
        b.inject(Injection::Garbage, &mut s2);
        assert_eq!(a.thrust.map(f64::to_bits), b.thrust.map(f64::to_bits));
        assert_ne!(s1, 42);
    }
}
