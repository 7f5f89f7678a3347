//! Force feedback, Eq. 47, through an energy tank.
//!
//!   tau_HD = -k1 q_dot - k2 ([p_dot_hmn; omega_hmn] - [p_dot; omega])
//!
//! from the MEASURED payload twist of the plant state. A 3-DoF device renders one channel, the
//! one the mapping commands: translation (world m/s, k2 in N per m/s) or rotation. In rotation
//! mode the device axes command roll-pitch-yaw rates, so the rotational mismatch is rendered in
//! those coordinates, v_dot_hmn - E(v)^-1 omega (= E^-1 of Eq. 47's omega mismatch; the paper's
//! Fig. 17a shows exactly v_dot_hmn - v_dot); at gimbal lock it falls back to the omega
//! mismatch. The world-axis force maps to the device by axes^T (the mapping's device -> world
//! rotation), then the damping -k1 q_dot is added in device axes. Forces in N, device frame.
//!
//! Passivity layer: an energy tank (Franken et al. 2011; Lee & Huang's PSPM, the paper's ref
//! 27, is the same idea of bounding injected energy by what was extracted). Chosen because
//! - the rendered force here is a velocity mismatch with no slave port or set position to
//!   modulate (PSPM's handle), and a time-domain passivity observer/controller needs a
//!   well-defined collocated port and chatters when samples drop;
//! - the tank needs only the device velocity, measured locally every cycle, so delays and
//!   dropped plant samples change what is rendered, never the energy accounting;
//! - it is a few lines, and its guarantee is an inequality anyone can check on a trace:
//!
//!   BOUND: sum_k max(0, F_k . v_k dt) <= T(0) + sum_k max(0, -F_k . v_k dt)
//!
//!   i.e. the energy the feedback injects into the device never exceeds the initial tank
//!   level plus the energy it extracted (damping, the hand working against the force); at any
//!   time the stored level is at most `capacity`, so energy stored for later use is bounded.
//!   F_k is the rendered force held over cycle k, v_k the device velocity sampled with it
//!   (rectangle rule, accurate to O(dt^2) per cycle at 1 kHz).
//!
//! When a cycle's injection F.v dt would exceed the level, only the force component along v is
//! reduced so the cycle uses exactly the rest (the dissipative and orthogonal parts stay); the
//! force never grows. Forces are saturated at the device's max force before the tank.

use crate::attitude::{
    rpy_from_quaternion, rpy_rates_from_world_rates, world_rates_from_rpy_rates,
};
use crate::driver::saturate;
use crate::mapping::{Mode, check_axes};
use crate::param::{ParamError, non_negative, positive};
use acts_shm_types::{HapticCommand, SystemState};
use nalgebra::{Matrix3, Vector3};

/// The measured payload twist and orientation (world).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeasuredPayload {
    /// p_dot (m/s).
    pub velocity: Vector3<f64>,
    /// omega (rad/s, world).
    pub angular_velocity: Vector3<f64>,
    /// v: roll-pitch-yaw (rad).
    pub rpy: Vector3<f64>,
}

impl MeasuredPayload {
    /// From the measured part of a plant state.
    pub fn from_system(s: &SystemState) -> Self {
        Self {
            velocity: Vector3::from(s.payload_velocity),
            angular_velocity: Vector3::from(s.payload_angular_velocity),
            rpy: rpy_from_quaternion(&s.payload_orientation),
        }
    }

    pub fn is_finite(&self) -> bool {
        self.velocity
            .iter()
            .chain(self.angular_velocity.iter())
            .chain(self.rpy.iter())
            .all(|x| x.is_finite())
    }
}

/// Energy tank (see the module doc). Energies in J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyTank {
    level: f64,
    capacity: f64,
    initial: f64,
    injected: f64,
    extracted: f64,
    dumped: f64,
}

impl EnergyTank {
    pub fn new(initial: f64, capacity: f64) -> Result<Self, ParamError> {
        non_negative("tank.initial", initial)?;
        positive("tank.capacity", capacity)?;
        if initial > capacity {
            return Err(ParamError::new(
                "tank.initial",
                initial,
                "must be <= tank.capacity",
            ));
        }
        Ok(Self {
            level: initial,
            capacity,
            initial,
            injected: 0.0,
            extracted: 0.0,
            dumped: 0.0,
        })
    }

    pub fn level(&self) -> f64 {
        self.level
    }
    pub fn capacity(&self) -> f64 {
        self.capacity
    }
    /// Energy injected into the device so far (J).
    pub fn injected(&self) -> f64 {
        self.injected
    }
    /// Energy extracted from the device so far (J).
    pub fn extracted(&self) -> f64 {
        self.extracted
    }
    /// The documented bound on `injected`: T(0) + extracted.
    pub fn bound(&self) -> f64 {
        self.initial + self.extracted
    }
    /// Extracted energy that overflowed the capacity (dissipated).
    pub fn dumped(&self) -> f64 {
        self.dumped
    }

    /// The force to render for `desired` at device velocity `v` over `dt`, and the accounting.
    /// Returns (force, limited).
    pub fn pass(
        &mut self,
        desired: &Vector3<f64>,
        v: &Vector3<f64>,
        dt: f64,
    ) -> (Vector3<f64>, bool) {
        let e = desired.dot(v) * dt;
        if !(e.is_finite() && dt > 0.0) {
            return (Vector3::zeros(), true);
        }
        if e <= 0.0 {
            self.extracted -= e;
            self.level -= e;
            if self.level > self.capacity {
                self.dumped += self.level - self.capacity;
                self.level = self.capacity;
            }
            return (*desired, false);
        }
        if e <= self.level {
            self.injected += e;
            self.level -= e;
            return (*desired, false);
        }
        // Remove part of the component along v so this cycle injects exactly the level.
        let v2 = v.norm_squared();
        let along = desired.dot(v) / v2; // > 0 here
        let alpha = 1.0 - self.level / e; // in (0, 1]
        let f = desired - v * (along * alpha);
        let e_f = f.dot(v) * dt;
        self.injected += e_f;
        self.level = (self.level - e_f).max(0.0);
        (f, true)
    }
}

/// Parameters of Eq. 47 and its passivity layer.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackParams {
    /// Cycle period (s).
    pub dt: f64,
    /// k1 >= 0: device damping (N s/m); small for transparency.
    pub k1: f64,
    /// k2 > 0, translation channel: N per (m/s) of mismatch.
    pub k2_translation: f64,
    /// k2 > 0, rotation channel: N per (rad/s) of mismatch.
    pub k2_rotation: f64,
    /// Saturation (N): the device's max force.
    pub max_force: f64,
    /// Device -> world rotation, the mapping's `axes`.
    pub axes: Matrix3<f64>,
    /// Tank start level and capacity (J).
    pub tank_initial: f64,
    pub tank_capacity: f64,
}

impl Default for FeedbackParams {
    /// k2 = 4 N per m/s: a DIB block of a 0.5 m/s push gives 2 N (under the Omni's 3.3 N);
    /// k2 = 10 N per rad/s: a blocked 0.2 rad/s push gives 2 N; k1 = 0.5 N s/m. The tank holds
    /// 0.5 J (about 0.2 J is the work of the full 3.3 N over the Omni's 6 cm reach) and starts
    /// at 0.2 J.
    fn default() -> Self {
        Self {
            dt: 1e-3,
            k1: 0.5,
            k2_translation: 4.0,
            k2_rotation: 10.0,
            max_force: 3.3,
            axes: Matrix3::identity(),
            tank_initial: 0.2,
            tank_capacity: 0.5,
        }
    }
}

impl FeedbackParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("feedback.dt", self.dt)?;
        non_negative("feedback.k1", self.k1)?;
        positive("feedback.k2_translation", self.k2_translation)?;
        positive("feedback.k2_rotation", self.k2_rotation)?;
        positive("feedback.max_force", self.max_force)?;
        check_axes("feedback.axes", &self.axes)?;
        EnergyTank::new(self.tank_initial, self.tank_capacity).map(|_| ())
    }
}

/// What one cycle rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rendered {
    /// Force to write to the device (N, device frame).
    pub force: Vector3<f64>,
    /// Eq. 47 before saturation and tank (after the safety gain).
    pub desired: Vector3<f64>,
    pub saturated: bool,
    pub tank_limited: bool,
}

/// Eq. 47 + saturation + energy tank. No allocation per call.
#[derive(Debug, Clone)]
pub struct ForceFeedback {
    p: FeedbackParams,
    tank: EnergyTank,
}

impl ForceFeedback {
    pub fn new(p: FeedbackParams) -> Result<Self, ParamError> {
        p.validate()?;
        let tank = EnergyTank::new(p.tank_initial, p.tank_capacity)?;
        Ok(Self { p, tank })
    }

    pub fn params(&self) -> &FeedbackParams {
        &self.p
    }

    pub fn tank(&self) -> &EnergyTank {
        &self.tank
    }

    /// Eq. 47 in device axes (no saturation, no tank). Without a (finite) payload measurement
    /// only the damping term remains.
    pub fn eq47(
        &self,
        cmd: &HapticCommand,
        payload: Option<&MeasuredPayload>,
        q_dot: &Vector3<f64>,
    ) -> Vector3<f64> {
        let damping = -q_dot * self.p.k1;
        let Some(m) = payload.filter(|m| m.is_finite()) else {
            return damping;
        };
        let world = match mode_of(cmd) {
            Mode::Translation => {
                let e = Vector3::from(cmd.velocity) - m.velocity;
                -e * self.p.k2_translation
            }
            Mode::Rotation => {
                let v_dot_hmn = Vector3::from(cmd.rpy_rate);
                let e = match rpy_rates_from_world_rates(&m.rpy, &m.angular_velocity) {
                    Some(v_dot) => v_dot_hmn - v_dot,
                    None => world_rates_from_rpy_rates(&m.rpy, &v_dot_hmn) - m.angular_velocity,
                };
                -e * self.p.k2_rotation
            }
        };
        self.p.axes.transpose() * world + damping
    }

    /// One cycle: Eq. 47 scaled by `gain` (the safety fade, 0..1), saturated, through the tank.
    pub fn render(
        &mut self,
        cmd: &HapticCommand,
        payload: Option<&MeasuredPayload>,
        q_dot: &Vector3<f64>,
        gain: f64,
    ) -> Rendered {
        let gain = if gain.is_finite() {
            gain.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let desired = self.eq47(cmd, payload, q_dot) * gain;
        let sat = saturate(&desired, self.p.max_force);
        let saturated = sat != desired;
        let (force, tank_limited) = if q_dot.iter().all(|x| x.is_finite()) {
            self.tank.pass(&sat, q_dot, self.p.dt)
        } else {
            (Vector3::zeros(), true)
        };
        Rendered {
            force,
            desired,
            saturated,
            tank_limited,
        }
    }
}

fn mode_of(cmd: &HapticCommand) -> Mode {
    if cmd.mode == Mode::Rotation.code() {
        Mode::Rotation
    } else {
        Mode::Translation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::TAU;

    fn cmd_v(v: [f64; 3]) -> HapticCommand {
        HapticCommand {
            velocity: v,
            device_ok: 1,
            ..Default::default()
        }
    }

    #[test]
    fn dib_block_of_a_plus_x_push_renders_minus_x() {
        let mut fb = ForceFeedback::new(FeedbackParams::default()).unwrap();
        // The DIB cancels a +0.5 m/s push: the payload stays, mismatch = p_dot_hmn.
        let still = MeasuredPayload::default();
        let r = fb.render(
            &cmd_v([0.5, 0.0, 0.0]),
            Some(&still),
            &Vector3::zeros(),
            1.0,
        );
        // -k2 * 0.5 = -2 N along x: it opposes the push (Fig. 13a).
        assert!((r.force - Vector3::new(-2.0, 0.0, 0.0)).norm() < 1e-12);
        // Following exactly: no force; lagging by 0.1 m/s: -0.4 N (virtual inertia).
        let follow = MeasuredPayload {
            velocity: Vector3::new(0.4, 0.0, 0.0),
            ..Default::default()
        };
        let r = fb.render(
            &cmd_v([0.4, 0.0, 0.0]),
            Some(&follow),
            &Vector3::zeros(),
            1.0,
        );
        assert_eq!(r.force, Vector3::zeros());
        let r = fb.render(
            &cmd_v([0.5, 0.0, 0.0]),
            Some(&follow),
            &Vector3::zeros(),
            1.0,
        );
        assert!((r.force.x + 0.4).abs() < 1e-12);
        // An obstacle below lifts the payload at 0.2 m/s with no command (the 40 s spike of
        // 5.1.1): -k2 (0 - 0.2) = +0.8 N, away from the obstacle.
        let up = MeasuredPayload {
            velocity: Vector3::new(0.0, 0.0, 0.2),
            ..Default::default()
        };
        let r = fb.render(&cmd_v([0.0; 3]), Some(&up), &Vector3::zeros(), 1.0);
        assert!((r.force.z - 0.8).abs() < 1e-12);
    }

    #[test]
    fn rotation_channel_and_damping() {
        let mut fb = ForceFeedback::new(FeedbackParams::default()).unwrap();
        let cmd = HapticCommand {
            velocity: [0.3, 0.0, 0.0], // ignored in rotation mode
            rpy_rate: [0.0, 0.0, 0.2],
            mode: 1,
            device_ok: 1,
            ..Default::default()
        };
        // Yaw blocked by the DIB (5.1.2): the z axis (yaw) pushes back with 10 * 0.2 = 2 N.
        let m = MeasuredPayload::default();
        let r = fb.render(&cmd, Some(&m), &Vector3::zeros(), 1.0);
        assert!((r.force - Vector3::new(0.0, 0.0, -2.0)).norm() < 1e-12);
        // Rotating at the commanded rate at roll 0.3, pitch 0.2: omega = E(v) v_dot_hmn, no force.
        let rpy = Vector3::new(0.3, 0.2, 0.1);
        let m = MeasuredPayload {
            rpy,
            angular_velocity: world_rates_from_rpy_rates(&rpy, &Vector3::new(0.0, 0.0, 0.2)),
            ..Default::default()
        };
        // Damping: moving the tip at 0.1 m/s along y adds -k1 * 0.1 = -0.05 N.
        let r = fb.render(&cmd, Some(&m), &Vector3::new(0.0, 0.1, 0.0), 1.0);
        assert!((r.force - Vector3::new(0.0, -0.05, 0.0)).norm() < 1e-12);
        // No plant state: damping only.
        let r = fb.render(&cmd, None, &Vector3::new(0.0, 0.1, 0.0), 1.0);
        assert!((r.force - Vector3::new(0.0, -0.05, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn force_saturates_at_the_device_max() {
        let mut fb = ForceFeedback::new(FeedbackParams::default()).unwrap();
        // 2 m/s and 1 m/s blocked: 8 N and 4 N -> 3.3 N along (-2, -1)/sqrt(5).
        let r = fb.render(
            &cmd_v([2.0, 1.0, 0.0]),
            Some(&MeasuredPayload::default()),
            &Vector3::zeros(),
            1.0,
        );
        assert!(r.saturated);
        assert!((r.force.norm() - 3.3).abs() < 1e-12);
        assert!((r.force.x / r.force.y - 2.0).abs() < 1e-12 && r.force.x < 0.0);
        // The safety gain scales before saturation: half of 8.94 N is still above 3.3 N.
        let r = fb.render(
            &cmd_v([0.5, 0.0, 0.0]),
            Some(&MeasuredPayload::default()),
            &Vector3::zeros(),
            0.25,
        );
        assert!((r.force.x + 0.5).abs() < 1e-12);
    }

    #[test]
    fn tank_limits_only_the_active_part() {
        let mut t = EnergyTank::new(0.001, 0.5).unwrap();
        let v = Vector3::new(0.1, 0.0, 0.0);
        // 2 N along v over 1 ms injects 0.2 mJ per cycle: five cycles empty the 1 mJ tank.
        for _ in 0..5 {
            let (f, lim) = t.pass(&Vector3::new(2.0, 1.0, 0.0), &v, 1e-3);
            assert!(!lim && f.x == 2.0);
        }
        assert!(t.level() < 1e-12);
        let (f, lim) = t.pass(&Vector3::new(2.0, 1.0, 0.0), &v, 1e-3);
        // Empty: the component along v goes, the orthogonal 1 N stays.
        assert!(lim && f.x.abs() < 1e-9 && f.y == 1.0);
        // Braking (-2 N against v) extracts 0.2 mJ and refills.
        let (f, lim) = t.pass(&Vector3::new(-2.0, 0.0, 0.0), &v, 1e-3);
        assert!(!lim && f.x == -2.0);
        assert!((t.level() - 2e-4).abs() < 1e-12);
        assert!(t.injected() <= t.bound() + 1e-15);
        assert_eq!(EnergyTank::new(1.0, 0.5).unwrap_err().field, "tank.initial");
    }

    #[test]
    fn no_delay_is_transparent() {
        // The operator moves the tip (0.02 m at 0.5 Hz and 2 mm at 3 Hz); the payload tracks the
        // command with a 0.15 s first-order lag, measured every cycle without delay.
        let mut fb = ForceFeedback::new(FeedbackParams::default()).unwrap();
        let (dt, lambda, tau) = (1e-3, 10.0, 0.15);
        let mut v_p = 0.0;
        let mut max_dev: f64 = 0.0;
        let mut min_level = f64::MAX;
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let w1 = std::f64::consts::TAU * 0.5;
            let w2 = std::f64::consts::TAU * 3.0;
            let q = 0.02 * (w1 * t).sin() + 0.002 * (w2 * t).sin();
            let q_dot = 0.02 * w1 * (w1 * t).cos() + 0.002 * w2 * (w2 * t).cos();
            let cmd = cmd_v([lambda * q, 0.0, 0.0]);
            let m = MeasuredPayload {
                velocity: Vector3::new(v_p, 0.0, 0.0),
                ..Default::default()
            };
            let qd = Vector3::new(q_dot, 0.0, 0.0);
            let r = fb.render(&cmd, Some(&m), &qd, 1.0);
            // Eq. 47 written out.
            let expected = -0.5 * q_dot - 4.0 * (lambda * q - v_p);
            max_dev = max_dev.max((r.force.x - expected).abs());
            assert!(!r.tank_limited && !r.saturated);
            min_level = min_level.min(fb.tank().level());
            v_p += (lambda * q - v_p) * dt / tau;
        }
        assert!(max_dev < 1e-12, "deviation from Eq. 47: {max_dev}");
        // The lag makes Eq. 47 act like damping: the tank only fills.
        assert!(min_level >= 0.2 - 1e-9);
        assert!(fb.tank().injected() < fb.tank().extracted());
    }

    /// One synthetic trace: tip motion with fast components, the payload tracking the command
    /// with a first-order lag, its measurement delayed and dropped (the last one held).
    /// Returns max over time of (injected - (T0 + extracted)) with the tank, and for the same
    /// Eq. 47 without a tank; both from an independent integral of F.v dt.
    fn trace(seed: u64, delay_s: f64, drop: f64) -> (f64, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (dt, lambda, n) = (1e-3, 10.0, 10_000);
        // Worst case for passivity: no damping (k1 = 0), a nearly empty tank (10 mJ).
        let p = FeedbackParams {
            k1: 0.0,
            tank_initial: 0.01,
            ..Default::default()
        };
        let mut fb = ForceFeedback::new(p.clone()).unwrap();
        let delay = (delay_s / dt).round() as usize;
        // A slow push plus the fast hand-device oscillation (6-25 Hz, a few mm) that delayed
        // velocity feedback feeds.
        let amps = [0.005, 0.002 + 0.002 * rng.random::<f64>(), 0.001];
        let freqs = [
            0.3 + rng.random::<f64>(),
            6.0 + 10.0 * rng.random::<f64>(),
            12.0 + 13.0 * rng.random::<f64>(),
        ];
        let phases: [f64; 3] = std::array::from_fn(|_| rng.random::<f64>() * TAU);
        let tau = 0.02 + 0.08 * rng.random::<f64>();
        let mut history = Vec::with_capacity(n);
        let (mut v_p, mut held) = (0.0, 0.0);
        let (mut inj, mut ext, mut inj_raw, mut ext_raw) = (0.0, 0.0, 0.0, 0.0);
        let (mut worst, mut worst_raw) = (f64::MIN, f64::MIN);
        for k in 0..n {
            let t = k as f64 * dt;
            let (mut q, mut q_dot) = (0.0, 0.0);
            for i in 0..3 {
                let w = TAU * freqs[i];
                q += amps[i] * (w * t + phases[i]).sin();
                q_dot += amps[i] * w * (w * t + phases[i]).cos();
            }
            history.push(v_p);
            if rng.random::<f64>() >= drop {
                held = if k >= delay { history[k - delay] } else { 0.0 };
            }
            let cmd = cmd_v([lambda * q, 0.0, 0.0]);
            let m = MeasuredPayload {
                velocity: Vector3::new(held, 0.0, 0.0),
                ..Default::default()
            };
            let qd = Vector3::new(q_dot, 0.0, 0.0);
            let r = fb.render(&cmd, Some(&m), &qd, 1.0);
            assert!(r.force.norm() <= p.max_force + 1e-12);
            let tank = fb.tank().level();
            assert!((0.0..=p.tank_capacity + 1e-12).contains(&tank));
            let e = r.force.dot(&qd) * dt;
            inj += e.max(0.0);
            ext += (-e).max(0.0);
            worst = worst.max(inj - (p.tank_initial + ext));
            // The same Eq. 47 without a tank (saturated only).
            let e_raw = saturate(&fb.eq47(&cmd, Some(&m), &qd), p.max_force).dot(&qd) * dt;
            inj_raw += e_raw.max(0.0);
            ext_raw += (-e_raw).max(0.0);
            worst_raw = worst_raw.max(inj_raw - (p.tank_initial + ext_raw));
            v_p += (lambda * q - v_p) * dt / tau;
        }
        // The tank's own counters agree with the independent integral.
        assert!((fb.tank().injected() - inj).abs() < 1e-9);
        assert!((fb.tank().extracted() - ext).abs() < 1e-9);
        (worst, worst_raw)
    }

    #[test]
    fn delays_and_drops_never_inject_more_than_the_bound() {
        let mut raw_violations = 0;
        let mut n = 0;
        for (i, delay) in [0.005, 0.01, 0.02, 0.035, 0.05].into_iter().enumerate() {
            for (j, drop) in [0.1, 0.3, 0.5].into_iter().enumerate() {
                let (worst, worst_raw) = trace(100 + (i * 3 + j) as u64, delay, drop);
                assert!(
                    worst <= 1e-12,
                    "delay {delay} drop {drop}: over the bound by {worst} J"
                );
                if worst_raw > 0.0 {
                    raw_violations += 1;
                }
                n += 1;
            }
        }
        // Without the tank, Eq. 47 does inject more than the bound where the delay puts the
        // fast motion's phase lag past pi (here 3 of the 15 cases, 35-50 ms, by up to 66 mJ):
        // the test exercises the limiter.
        assert!(raw_violations >= 3, "{raw_violations}/{n}");
    }
}
