//! Braking to rest with a smooth deceleration: how every hold in acts ends a motion it
//! inherits (the controller's braking reference, the vehicles' on-board hold, and the fault
//! report that judges them against it).
//!
//! Conventions: SI units; a motion of speed `s0 >= 0` along a fixed direction, a peak
//! deceleration `a > 0`. The speed falls as a half cosine,
//! `s(t) = s0 (1 + cos(pi t / T)) / 2` over `T = pi s0 / (2 a)`, so the deceleration
//! `a sin(pi t / T)` starts and ends at zero. A step in acceleration, as a constant
//! deceleration has at both ends, swings the payload on its cables and kicks it again when the
//! controller takes over mid-brake. The distance to rest is `s0 T / 2 = pi s0^2 / (4 a)`,
//! pi/2 times that of a constant deceleration `a`.

use nalgebra::Vector3;
use std::f64::consts::PI;

/// Where a braking motion is `t` s after it began.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeState {
    /// Distance travelled along the motion.
    pub travelled: f64,
    /// Speed along the motion (>= 0).
    pub speed: f64,
    /// Acceleration along the motion (<= 0 while braking).
    pub acceleration: f64,
}

/// How long braking from `s0` at peak deceleration `a` takes (s); 0 without a valid motion.
pub fn braking_time(s0: f64, a: f64) -> f64 {
    if s0 > 0.0 && a > 0.0 && s0.is_finite() {
        PI * s0 / (2.0 * a)
    } else {
        0.0
    }
}

/// Distance to rest from `s0` at peak deceleration `a`: `pi s0^2 / (4 a)`.
pub fn stopping_distance(s0: f64, a: f64) -> f64 {
    0.5 * s0 * braking_time(s0, a)
}

/// The braking motion `t` s (clamped at >= 0) after it began at speed `s0`.
pub fn brake(s0: f64, a: f64, t: f64) -> BrakeState {
    let big_t = braking_time(s0, a);
    let t = t.max(0.0);
    if t >= big_t {
        return BrakeState {
            travelled: 0.5 * s0.max(0.0) * big_t,
            speed: 0.0,
            acceleration: 0.0,
        };
    }
    let phase = PI * t / big_t;
    BrakeState {
        travelled: 0.5 * s0 * (t + big_t / PI * phase.sin()),
        speed: 0.5 * s0 * (1.0 + phase.cos()),
        acceleration: -a * phase.sin(),
    }
}

/// A point braking from `p0` at velocity `v0`: its position, velocity and acceleration `t` s
/// later, along `v0`.
pub fn brake_along(
    p0: &Vector3<f64>,
    v0: &Vector3<f64>,
    a: f64,
    t: f64,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let s0 = v0.norm();
    if !(s0 > 1e-12 && s0.is_finite()) {
        return (*p0, Vector3::zeros(), Vector3::zeros());
    }
    let dir = v0 / s0;
    let b = brake(s0, a, t);
    (p0 + dir * b.travelled, dir * b.speed, dir * b.acceleration)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_and_acceleration_are_the_derivatives_of_the_path() {
        let (s0, a, h) = (0.8, 0.5, 1e-6);
        for k in 1..50 {
            let t = k as f64 * 0.05;
            let (lo, mid, hi) = (brake(s0, a, t - h), brake(s0, a, t), brake(s0, a, t + h));
            let v = (hi.travelled - lo.travelled) / (2.0 * h);
            let acc = (hi.speed - lo.speed) / (2.0 * h);
            assert!(
                (v - mid.speed).abs() < 1e-6,
                "t {t}: speed {} vs {v}",
                mid.speed
            );
            assert!((acc - mid.acceleration).abs() < 1e-5, "t {t}: accel");
        }
    }

    #[test]
    fn deceleration_rises_from_zero_peaks_at_the_bound_and_ends_at_zero() {
        let (s0, a) = (1.0, 0.5);
        let big_t = braking_time(s0, a);
        assert_eq!(brake(s0, a, 0.0).acceleration, 0.0);
        assert!((brake(s0, a, big_t / 2.0).acceleration + a).abs() < 1e-12);
        assert!(brake(s0, a, big_t - 1e-9).acceleration.abs() < 1e-6);
        let lowest = (0..=1000)
            .map(|k| brake(s0, a, k as f64 * big_t / 1000.0).acceleration)
            .fold(0.0, f64::min);
        assert!(lowest >= -a - 1e-12, "deceleration {lowest} beyond {a}");
    }

    #[test]
    fn it_comes_to_rest_pi_over_two_farther_than_a_constant_deceleration() {
        let (s0, a) = (1.0, 0.5);
        let end = brake(s0, a, 10.0);
        assert_eq!((end.speed, end.acceleration), (0.0, 0.0));
        let constant = s0 * s0 / (2.0 * a);
        assert!((end.travelled - PI / 2.0 * constant).abs() < 1e-12);
        assert_eq!(end.travelled, stopping_distance(s0, a));
        // Continuous at the stop.
        let just_before = brake(s0, a, braking_time(s0, a) - 1e-9);
        assert!((just_before.travelled - end.travelled).abs() < 1e-9);
    }

    #[test]
    fn a_point_at_rest_stays() {
        let p0 = Vector3::new(1.0, 2.0, 3.0);
        let (p, v, acc) = brake_along(&p0, &Vector3::zeros(), 0.5, 1.0);
        assert_eq!((p, v, acc), (p0, Vector3::zeros(), Vector3::zeros()));
        let (p, _, _) = brake_along(&p0, &Vector3::new(0.0, -0.4, 0.0), 0.5, 5.0);
        assert!((p - Vector3::new(1.0, 2.0 - stopping_distance(0.4, 0.5), 3.0)).norm() < 1e-12);
    }
}
