//! Braking hold: what the controller tracks while references are stale. The last valid
//! reference is brought to rest within the generator's shaping bounds (Eqs. 48-49:
//! acceleration bounded by `A`), instead of stopping dead: a payload cruising at
//! 1 m/s that is told to be at rest where it is gets pulled back with the full task-space
//! gain, and its cables slacken and snap.
//!
//! Conventions: world frame, SI units; roll-pitch-yaw as in the reference. The whole reference
//! (payload pose, anchors, cable directions) moves as one rigid body from its state at the
//! last valid reference: translation along v0 and rotation about omega0 (world), each with
//! the smooth stop of [`acts_model::braking`] (deceleration rising to `a_max`, `alpha_max` and
//! back to zero, so neither the hold nor the return of references meets a step in
//! acceleration); it stops after pi |v0| / (2 a_max) s. The formation's internal motions (each
//! cable direction turning relative to the payload: the squeeze, the avoidance's deflection)
//! brake the same way when the cable lengths are given ([`BrakingReference::with_cables`]),
//! each direction turning on about its axis at t0 (a rotation, so the anchor stays on the
//! cable-length sphere) at peak `limits.elevation_acceleration_max`. Stopping them at once
//! steps the anchors' reference velocities: a fleet deflected by a wall at the passage entry
//! jerks and rolls the payload.
//!
//! The hold is a closed-form function of the time since the last valid reference, so it does
//! not depend on how often the controller runs while it holds.

use acts_model::{rotation_exp, rotation_from_rpy, rpy_from_rotation};
use acts_shm_types::{MAX_UAVS, Reference};
use nalgebra::{Matrix3, Vector3};

/// Distance, speed and signed acceleration along one axis after `t` s of braking from
/// `s0 >= 0` at peak deceleration `a > 0` (the smooth stop of [`acts_model::braking`]).
fn brake_1d(s0: f64, a: f64, t: f64) -> (f64, f64, f64) {
    let b = acts_model::braking::brake(s0, a, t);
    (b.travelled, b.speed, b.acceleration)
}

/// The last valid reference and how it brakes.
#[derive(Debug, Clone, Copy)]
pub struct BrakingReference {
    start: Reference,
    rotation0: Matrix3<f64>,
    a_max: f64,
    alpha_max: f64,
    /// Cable lengths (m; 0: that cable moves rigidly) and the peak angular deceleration of the
    /// cable directions (rad/s^2; 0: internal motions stop at once).
    rho: [f64; MAX_UAVS],
    cable_alpha_max: f64,
    /// Each braked cable's motion at t0 (None: it moves rigidly), taken once at engage.
    cables: [Option<CableMotion>; MAX_UAVS],
}

/// One cable's internal motion at t0: attachment arm and direction (world) and the axis and
/// rate of the direction's turn relative to the payload.
#[derive(Debug, Clone, Copy)]
struct CableMotion {
    b0: Vector3<f64>,
    n0: Vector3<f64>,
    axis: Vector3<f64>,
    rate: f64,
}

impl BrakingReference {
    /// Brakes from `r` with the translation and rotation acceleration bounds (m/s^2, rad/s^2,
    /// both > 0: the config's `limits` validate them).
    pub fn engage(r: &Reference, a_max: f64, alpha_max: f64) -> Self {
        Self {
            start: *r,
            rotation0: rotation_from_rpy(&Vector3::from(r.rpy)),
            a_max,
            alpha_max,
            rho: [0.0; MAX_UAVS],
            cable_alpha_max: 0.0,
            cables: [None; MAX_UAVS],
        }
    }

    /// Brakes the cables' internal motions too: cable `i` is `rho[i]` m long, the directions'
    /// peak angular deceleration is `alpha` rad/s^2 (> 0).
    pub fn with_cables(mut self, rho: [f64; MAX_UAVS], alpha: f64) -> Self {
        self.rho = rho;
        self.cable_alpha_max = alpha;
        let m = (self.start.count as usize).min(MAX_UAVS);
        self.cables = core::array::from_fn(|i| if i < m { self.cable_motion(i) } else { None });
        self
    }

    /// Cable `i`'s motion at t0, if it is braked (not moved rigidly).
    fn cable_motion(&self, i: usize) -> Option<CableMotion> {
        let (s, rho) = (&self.start, self.rho[i]);
        if !(rho > 0.0 && self.cable_alpha_max > 0.0) {
            return None;
        }
        let p0 = Vector3::from(s.position);
        let (v0, w0) = (Vector3::from(s.velocity), Vector3::from(s.angular_velocity));
        let n0 = Vector3::from(s.cable_direction[i]).try_normalize(1e-12)?;
        let b0 = Vector3::from(s.anchor[i]) - p0 - n0 * rho;
        // Direction rate from the anchor's velocity relative to the attachment point.
        let n_dot = (Vector3::from(s.anchor_velocity[i]) - v0 - w0.cross(&b0)) / rho;
        // Its turn rate, less the payload's own rotation (the part of w0 across n0).
        let w_int = n0.cross(&n_dot) - (w0 - n0 * n0.dot(&w0));
        let (axis, rate) = unit_and_norm(&w_int);
        Some(CableMotion { b0, n0, axis, rate })
    }

    /// Where the stop ends: p0 + pi |v0|^2 / (4 a_max) along v0.
    pub fn stopping_point(&self) -> Vector3<f64> {
        self.at(f64::INFINITY).0
    }

    /// Payload position and the reference at `t` s (clamped at >= 0) after the last valid one.
    fn at(&self, t: f64) -> (Vector3<f64>, Reference) {
        let t = t.max(0.0);
        let s = &self.start;
        let p0 = Vector3::from(s.position);
        let v0 = Vector3::from(s.velocity);
        let w0 = Vector3::from(s.angular_velocity);
        let (dir, speed0) = unit_and_norm(&v0);
        let (axis, rate0) = unit_and_norm(&w0);
        let (d, speed, acc) = brake_1d(speed0, self.a_max, t);
        let (theta, rate, alpha) = brake_1d(rate0, self.alpha_max, t);
        let p = p0 + dir * d;
        let v = dir * speed;
        let a = dir * acc;
        let w = axis * rate;
        let dw = axis * alpha;
        // The rigid motion since the last reference: rotation q about the world axis.
        let q = rotation_exp(&(axis * theta));
        let mut r = *s;
        r.position = p.into();
        r.rpy = rpy_from_rotation(&(q * self.rotation0)).into();
        r.velocity = v.into();
        r.angular_velocity = w.into();
        r.acceleration = a.into();
        r.angular_acceleration = dw.into();
        let m = (s.count as usize).min(MAX_UAVS);
        for i in 0..m {
            let Some(c) = self.cables[i] else {
                let arm = q * (Vector3::from(s.anchor[i]) - p0);
                r.anchor[i] = (p + arm).into();
                r.anchor_velocity[i] = (v + w.cross(&arm)).into();
                r.anchor_acceleration[i] = (a + dw.cross(&arm) + w.cross(&w.cross(&arm))).into();
                r.cable_direction[i] = (q * Vector3::from(s.cable_direction[i])).into();
                continue;
            };
            // n(t) = q R_int(t) n0, the turn's axis carried by the payload (ax = q axis).
            let turn = brake_1d(c.rate, self.cable_alpha_max, t);
            let (th, th_dot, th_ddot) = turn;
            let rho = self.rho[i];
            let ax = q * c.axis;
            let n = q * (rotation_exp(&(c.axis * th)) * c.n0);
            let arm = q * c.b0 + n * rho;
            let n_dot = w.cross(&n) + ax.cross(&n) * th_dot;
            let arm_dot = w.cross(&arm) + ax.cross(&n) * (rho * th_dot);
            let arm_ddot = dw.cross(&arm)
                + w.cross(&arm_dot)
                + (ax.cross(&n) * th_ddot + (w.cross(&ax).cross(&n) + ax.cross(&n_dot)) * th_dot)
                    * rho;
            r.anchor[i] = (p + arm).into();
            r.anchor_velocity[i] = (v + arm_dot).into();
            r.anchor_acceleration[i] = (a + arm_ddot).into();
            r.cable_direction[i] = n.into();
        }
        (p, r)
    }

    /// The reference `t` s after the last valid one.
    pub fn reference_at(&self, t: f64) -> Reference {
        self.at(t).1
    }
}

fn unit_and_norm(v: &Vector3<f64>) -> (Vector3<f64>, f64) {
    let n = v.norm();
    if n > 1e-12 && n.is_finite() {
        (v / n, n)
    } else {
        (Vector3::zeros(), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cruising(v: [f64; 3], w: [f64; 3]) -> Reference {
        let mut r = Reference {
            count: 2,
            position: [1.0, 2.0, 3.0],
            rpy: [0.0, 0.0, 0.3],
            velocity: v,
            angular_velocity: w,
            ..Default::default()
        };
        r.anchor[0] = [2.0, 2.0, 4.5];
        r.anchor[1] = [0.0, 2.0, 4.5];
        r.cable_direction[0] = [0.6, 0.0, 0.8];
        r.cable_direction[1] = [-0.6, 0.0, 0.8];
        for i in 0..2 {
            r.anchor_velocity[i] = v;
        }
        r
    }

    #[test]
    fn a_cruising_reference_stops_smoothly_after_pi_v_squared_over_four_a() {
        // 1 m/s at the default 0.5 m/s^2: stops after pi s and pi/2 m.
        let b = BrakingReference::engage(&cruising([1.0, 0.0, 0.0], [0.0; 3]), 0.5, 0.3);
        let stop = 1.0 + std::f64::consts::FRAC_PI_2;
        assert!((b.stopping_point() - Vector3::new(stop, 2.0, 3.0)).norm() < 1e-12);
        let at0 = b.reference_at(0.0);
        assert_eq!(
            at0.velocity,
            [1.0, 0.0, 0.0],
            "no velocity jump at the start"
        );
        assert_eq!(
            at0.position,
            [1.0, 2.0, 3.0],
            "no position jump at the start"
        );
        assert_eq!(
            at0.acceleration, [0.0; 3],
            "no acceleration step at the start"
        );
        // Half-way: half the speed, the full deceleration.
        let mid = b.reference_at(std::f64::consts::FRAC_PI_2);
        assert!((mid.velocity[0] - 0.5).abs() < 1e-12);
        assert!((mid.acceleration[0] + 0.5).abs() < 1e-12);
        let end = b.reference_at(5.0);
        assert_eq!(end.velocity, [0.0; 3]);
        assert_eq!(end.acceleration, [0.0; 3]);
        assert!((end.position[0] - stop).abs() < 1e-12);
    }

    #[test]
    fn speed_never_rises_and_never_decelerates_faster_than_the_bound() {
        let b = BrakingReference::engage(&cruising([0.6, -0.3, 0.1], [0.0; 3]), 0.5, 0.3);
        let mut last = f64::INFINITY;
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            let r = b.reference_at(t);
            let s = Vector3::from(r.velocity).norm();
            assert!(s <= last + 1e-12);
            if last.is_finite() {
                assert!(last - s <= 0.5 * 1e-3 + 1e-12);
            }
            last = s;
        }
        assert_eq!(last, 0.0);
    }

    #[test]
    fn the_anchors_move_with_the_payload_as_one_body() {
        // Translating and yawing: every anchor keeps its distance to the payload, and its
        // velocity is the rigid-body one.
        let r0 = cruising([0.8, 0.0, 0.0], [0.0, 0.0, 0.2]);
        let b = BrakingReference::engage(&r0, 0.5, 0.3);
        for t in [0.0, 0.3, 0.7, 2.0] {
            let r = b.reference_at(t);
            let p = Vector3::from(r.position);
            for i in 0..2 {
                let arm0 = Vector3::from(r0.anchor[i]) - Vector3::from(r0.position);
                let arm = Vector3::from(r.anchor[i]) - p;
                assert!((arm.norm() - arm0.norm()).abs() < 1e-12);
                let rigid =
                    Vector3::from(r.velocity) + Vector3::from(r.angular_velocity).cross(&arm);
                assert!((Vector3::from(r.anchor_velocity[i]) - rigid).norm() < 1e-12);
                assert!((Vector3::from(r.cable_direction[i]).norm() - 1.0).abs() < 1e-12);
            }
        }
        // Yaw 0.2 rad/s at 0.3 rad/s^2 stops after pi/3 s, pi/30 rad further.
        let end = b.reference_at(10.0);
        assert!((end.rpy[2] - (0.3 + std::f64::consts::PI / 30.0)).abs() < 1e-9);
        assert_eq!(end.angular_velocity, [0.0; 3]);
    }

    #[test]
    fn a_turning_cable_brakes_its_turn_on_the_cable_length_sphere() {
        // At rest, cable 0 (2.5 m) squeezing at 0.1 rad/s about -y (its elevation rising):
        // the anchor keeps its velocity at t0, stays 2.5 m from the attachment, its velocity
        // and acceleration are the derivatives of its path, and the turn stops pi 0.1^2 /
        // (4 0.3) rad further on.
        let mut r0 = cruising([0.0; 3], [0.0; 3]);
        let rho = 2.5;
        let (n0, b0) = (Vector3::new(0.6, 0.0, 0.8), Vector3::new(0.3, 0.0, 0.1));
        let p0 = Vector3::from(r0.position);
        r0.cable_direction[0] = n0.into();
        r0.anchor[0] = (p0 + b0 + n0 * rho).into();
        let axis = Vector3::new(0.0, -1.0, 0.0);
        r0.anchor_velocity[0] = (axis.cross(&n0) * (0.1 * rho)).into();
        let mut lengths = [0.0; MAX_UAVS];
        lengths[0] = rho;
        let b = BrakingReference::engage(&r0, 0.5, 0.3).with_cables(lengths, 0.3);
        let at0 = b.reference_at(0.0);
        for k in 0..3 {
            assert!((at0.anchor_velocity[0][k] - r0.anchor_velocity[0][k]).abs() < 1e-12);
            assert!((at0.anchor[0][k] - r0.anchor[0][k]).abs() < 1e-12);
        }
        let h = 1e-5;
        for t in [0.1, 0.4, 0.9] {
            let (lo, mid, hi) = (
                b.reference_at(t - h),
                b.reference_at(t),
                b.reference_at(t + h),
            );
            let a = |r: &Reference| Vector3::from(r.anchor[0]);
            let av = |r: &Reference| Vector3::from(r.anchor_velocity[0]);
            assert!(((a(&mid) - p0 - b0).norm() - rho).abs() < 1e-12);
            assert!(
                ((a(&hi) - a(&lo)) / (2.0 * h) - av(&mid)).norm() < 1e-6,
                "t {t}"
            );
            let acc = (av(&hi) - av(&lo)) / (2.0 * h);
            assert!(
                (acc - Vector3::from(mid.anchor_acceleration[0])).norm() < 1e-5,
                "t {t}"
            );
        }
        let end = b.reference_at(10.0);
        assert_eq!(end.anchor_velocity[0], [0.0; 3]);
        let turned = Vector3::from(end.cable_direction[0]).angle(&n0);
        let want = std::f64::consts::PI * 0.01 / 1.2;
        assert!(
            (turned - want).abs() < 1e-9,
            "turned {turned} rad, want {want}"
        );
        // Cable 1 is not given a length: it moves with the payload.
        assert_eq!(end.anchor[1], r0.anchor[1]);
    }

    #[test]
    fn a_reference_at_rest_stays_where_it_is() {
        let r0 = cruising([0.0; 3], [0.0; 3]);
        let b = BrakingReference::engage(&r0, 0.5, 0.3);
        let r = b.reference_at(3.0);
        assert_eq!(r.position, r0.position);
        assert_eq!(r.anchor, r0.anchor);
        assert!(
            r.rpy
                .iter()
                .zip(r0.rpy.iter())
                .all(|(a, b)| (a - b).abs() < 1e-12)
        );
    }
}
