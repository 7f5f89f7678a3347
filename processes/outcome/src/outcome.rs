//! Outcome of a session, from the plant's ground truth and the generator's reference.
//!
//! Pure: fed one sample at a time, in any interleaving of the two streams (states and
//! references are matched by tick). Position error is |p - p_ref| (m), orientation error the
//! angle of R_ref^T R (deg). Clearance is the plant's distance to the nearest obstacle; the
//! separation of the formation from itself (UAV to UAV, cable to cable) is computed here from
//! the ground truth ([`crate::geometry`]), since the plant lets the UAVs pass through each other.

use crate::geometry::{Closest, Geometry};
use acts_config::{Config, DisturbancePreset};
use acts_shm_types::{MAX_UAVS, PlantState, Reference};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Ticks kept until the other stream catches up: more than the two subscriber buffers
/// (1024 each) can hold, so matching never depends on how the monitor was scheduled.
const RING: usize = 4096;

/// Ground truth of one tick kept until its reference arrives: tick, position, orientation.
type TickPose = (u64, Vector3<f64>, UnitQuaternion<f64>);
/// Operator command of one tick: tick, commanded velocity, felt force (world), elevation rate.
type TickCommand = (u64, Vector3<f64>, Vector3<f64>, f64);
/// Reference of one tick: tick, position, orientation, translation DIB active.
type TickRef = (u64, Vector3<f64>, UnitQuaternion<f64>, bool);

/// Deviation figures of one disturbance phase (section 5.2).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseRecovery {
    pub name: String,
    pub start_s: f64,
    pub end_s: f64,
    /// Largest deviation while the disturbance acted.
    pub max_position_m: f64,
    pub max_orientation_deg: f64,
    /// Largest deviation in the check window ending settle_time after the phase.
    pub settled_position_m: f64,
    pub settled_orientation_deg: f64,
    /// Last time after the end at which the deviation exceeded the bounds, minus the end.
    pub settle_s: f64,
    pub recovered: bool,
    /// Whether the session ran long enough to judge.
    pub observed: bool,
}

#[derive(Debug, Clone)]
pub struct Outcome {
    dt: f64,
    goal: acts_config::Goal,
    settle_pos: f64,
    settle_deg: f64,
    settle_time: f64,
    ring: Vec<Option<TickPose>>,
    commands: Vec<Option<TickCommand>>,
    refs: Vec<Option<TickRef>>,
    /// Time the operator held "shrink" (elevation rate > 0) and "open" (< 0), s.
    pub shrink_s: f64,
    pub open_s: f64,
    /// When the operator first held "shrink" and "open" (s).
    pub shrink_start_s: Option<f64>,
    pub open_start_s: Option<f64>,
    /// While the DIB blocked a translation push: mean felt force along the push (N; negative
    /// means it opposes the push, the sign the paper shows in Fig. 13a) and the ticks counted.
    feedback_along_push_sum: f64,
    pub feedback_along_push_ticks: u64,
    pub ticks: u64,
    pub tracked: u64,
    sum_sq: f64,
    pub max_orientation_error_deg: f64,
    pub max_position_error_m: f64,
    pub tension_min_n: f64,
    pub tension_max_n: f64,
    pub collision_ticks: u64,
    pub collisions: u64,
    in_contact: bool,
    pub min_obstacle_distance_m: f64,
    pub min_clearance_payload_m: f64,
    pub min_clearance_cable_m: f64,
    pub min_clearance_uav_m: f64,
    /// The closest approach of two UAVs (surface to surface, m) and of two cables (centre
    /// lines, m), with the pair and when (s).
    pub min_uav_separation: Option<(Closest, f64)>,
    pub min_cable_distance: Option<(Closest, f64)>,
    geometry: Geometry,
    /// Per obstacle (config order, the first MAX_OBSTACLE_CLEARANCES): its shape and the
    /// minimum clearance of the payload, the cables and the UAVs to it (m).
    pub per_obstacle: Vec<(&'static str, [f64; 3])>,
    pub dib_active_ticks: u64,
    pub dib_intervals: Vec<(f64, f64)>,
    dib_open: Option<f64>,
    pub max_feedback_force_n: f64,
    /// The feedback's energy tank at the last command: energy into the device and its bound
    /// (J), and the largest excess of the one over the other seen (J; <= 0: passive).
    pub tank_injected_j: f64,
    pub tank_bound_j: f64,
    pub tank_excess_j: Option<f64>,
    pub time_to_goal_s: Option<f64>,
    pub phases: Vec<PhaseRecovery>,
    pub first_time_s: Option<f64>,
    pub last_time_s: f64,
}

impl Outcome {
    pub fn new(cfg: &Config) -> Self {
        let d = &cfg.disturbances;
        let mut phases = Vec::new();
        if d.preset == DisturbancePreset::Paper {
            for (k, name) in ["D1", "D2", "D3", "D4"].iter().enumerate() {
                let start = d.start_s + k as f64 * (d.phase_s + d.gap_s);
                phases.push(PhaseRecovery {
                    name: name.to_string(),
                    start_s: start,
                    end_s: start + d.phase_s,
                    ..Default::default()
                });
            }
        }
        Self {
            dt: cfg.plant.dt,
            goal: cfg.goal.clone(),
            settle_pos: cfg.monitor.settle_position_m,
            settle_deg: cfg.monitor.settle_orientation_deg,
            settle_time: cfg.monitor.settle_time_s,
            ring: vec![None; RING],
            commands: vec![None; RING],
            refs: vec![None; RING],
            shrink_s: 0.0,
            open_s: 0.0,
            shrink_start_s: None,
            open_start_s: None,
            feedback_along_push_sum: 0.0,
            feedback_along_push_ticks: 0,
            ticks: 0,
            tracked: 0,
            sum_sq: 0.0,
            max_orientation_error_deg: 0.0,
            max_position_error_m: 0.0,
            tension_min_n: f64::INFINITY,
            tension_max_n: f64::NEG_INFINITY,
            collision_ticks: 0,
            collisions: 0,
            in_contact: false,
            min_obstacle_distance_m: f64::INFINITY,
            min_clearance_payload_m: f64::INFINITY,
            min_clearance_cable_m: f64::INFINITY,
            min_clearance_uav_m: f64::INFINITY,
            min_uav_separation: None,
            min_cable_distance: None,
            geometry: Geometry::from_config(cfg),
            per_obstacle: cfg
                .obstacles
                .iter()
                .take(acts_shm_types::MAX_OBSTACLE_CLEARANCES)
                .map(|o| (o.kind(), [f64::INFINITY; 3]))
                .collect(),
            dib_active_ticks: 0,
            dib_intervals: Vec::new(),
            dib_open: None,
            max_feedback_force_n: 0.0,
            tank_injected_j: 0.0,
            tank_bound_j: 0.0,
            tank_excess_j: None,
            time_to_goal_s: None,
            phases,
            first_time_s: None,
            last_time_s: 0.0,
        }
    }

    fn quat(q: &[f64; 4]) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
    }

    /// One plant state (ground truth).
    pub fn on_state(&mut self, tick: u64, s: &PlantState) {
        // Live samples skip the decoder's range check: clamp, never index past the arrays.
        let m = (s.count as usize).min(MAX_UAVS);
        let t = &s.truth;
        self.ticks += 1;
        self.first_time_s.get_or_insert(s.time_s);
        self.last_time_s = s.time_s;
        // Tick 0 is the initial state, published before the first physics step: its
        // tensions are not solved yet (zero), so they are not a measurement.
        if tick > 0 {
            for &x in &t.tension[..m] {
                self.tension_min_n = self.tension_min_n.min(x);
                self.tension_max_n = self.tension_max_n.max(x);
            }
        }
        let contact = s.collision != 0;
        if contact {
            self.collision_ticks += 1;
            if !self.in_contact {
                self.collisions += 1;
            }
        }
        self.in_contact = contact;
        let cp = s.clearance_payload;
        let cc = s.clearance_cable[..m]
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let cu = s.clearance_uav[..m]
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        self.min_clearance_payload_m = self.min_clearance_payload_m.min(cp);
        self.min_clearance_cable_m = self.min_clearance_cable_m.min(cc);
        self.min_clearance_uav_m = self.min_clearance_uav_m.min(cu);
        self.min_obstacle_distance_m = self.min_obstacle_distance_m.min(cp.min(cc).min(cu));
        let pose = self.geometry.pose(t);
        let keep = |best: &mut Option<(Closest, f64)>, now: Option<Closest>| {
            if let Some(c) = now
                && best.is_none_or(|(b, _)| c.distance < b.distance)
            {
                *best = Some((c, s.time_s));
            }
        };
        keep(
            &mut self.min_uav_separation,
            pose.uav_separation(m, self.geometry.uav_radius),
        );
        keep(&mut self.min_cable_distance, pose.cable_distance(m));
        for ((_, mins), now) in self.per_obstacle.iter_mut().zip(&s.clearance_obstacle) {
            for (m, d) in mins.iter_mut().zip(now) {
                *m = m.min(*d);
            }
        }

        let p = Vector3::from(t.payload_position);
        let q = Self::quat(&t.payload_orientation);
        if self.time_to_goal_s.is_none()
            && self
                .goal
                .reached(&t.payload_position, &t.payload_orientation)
        {
            self.time_to_goal_s = Some(s.time_s);
        }
        let slot = (tick as usize) % RING;
        self.ring[slot] = Some((tick, p, q));
        if let Some((k, p_ref, q_ref, _)) = self.refs[slot]
            && k == tick
        {
            self.track(tick as f64 * self.dt, &p, &q, &p_ref, &q_ref);
        }
    }

    /// One reference; compared with the state of the same tick.
    pub fn on_reference(&mut self, tick: u64, r: &Reference) {
        let time = tick as f64 * self.dt;
        let active = r.diag.dib_active_trn != 0 || r.diag.dib_active_rot != 0;
        if active {
            self.dib_active_ticks += 1;
            self.dib_open.get_or_insert(time);
        } else if let Some(t0) = self.dib_open.take() {
            self.dib_intervals.push((t0, time));
        }
        let p_ref = Vector3::from(r.position);
        let q_ref = UnitQuaternion::from_euler_angles(r.rpy[0], r.rpy[1], r.rpy[2]);
        let trn = r.diag.dib_active_trn != 0;
        let slot = (tick as usize) % RING;
        self.refs[slot] = Some((tick, p_ref, q_ref, trn));
        // Whichever of the two streams arrives second completes the tick.
        if let Some((k, p, q)) = self.ring[slot]
            && k == tick
        {
            self.track(time, &p, &q, &p_ref, &q_ref);
        }
        if trn
            && let Some((k, v, f, _)) = self.commands[slot]
            && k == tick
        {
            self.felt(&v, &f);
        }
    }

    /// The command of a tick is what the DIB of that tick filtered.
    fn felt(&mut self, v: &Vector3<f64>, f: &Vector3<f64>) {
        if v.norm() > 1e-6 {
            self.feedback_along_push_sum += f.dot(&(v / v.norm()));
            self.feedback_along_push_ticks += 1;
        }
    }

    /// Tracking error of one tick (its state and its reference).
    fn track(
        &mut self,
        time: f64,
        p: &Vector3<f64>,
        q: &UnitQuaternion<f64>,
        p_ref: &Vector3<f64>,
        q_ref: &UnitQuaternion<f64>,
    ) {
        let e_p = (p - p_ref).norm();
        let e_r = q_ref.angle_to(q).to_degrees();
        self.tracked += 1;
        self.sum_sq += e_p * e_p;
        self.max_position_error_m = self.max_position_error_m.max(e_p);
        self.max_orientation_error_deg = self.max_orientation_error_deg.max(e_r);
        for ph in &mut self.phases {
            if time >= ph.start_s && time < ph.end_s {
                ph.max_position_m = ph.max_position_m.max(e_p);
                ph.max_orientation_deg = ph.max_orientation_deg.max(e_r);
            }
            let after = time - ph.end_s;
            if after >= 0.0 && after < self.settle_time {
                if e_p > self.settle_pos || e_r > self.settle_deg {
                    ph.settle_s = ph.settle_s.max(after);
                }
                if after >= self.settle_time - 0.5 {
                    ph.settled_position_m = ph.settled_position_m.max(e_p);
                    ph.settled_orientation_deg = ph.settled_orientation_deg.max(e_r);
                }
                if after >= self.settle_time - 2.5 * self.dt {
                    ph.observed = true;
                }
            }
        }
    }

    /// One operator command (haptic record): felt force, buttons, kept for its reference.
    pub fn on_command(&mut self, tick: u64, c: &acts_shm_types::HapticCommand) {
        let f = Vector3::from(c.feedback_force_world);
        if f.norm().is_finite() {
            self.max_feedback_force_n = self.max_feedback_force_n.max(f.norm());
        }
        let (injected, bound) = (c.tank_injected_j, c.tank_bound_j);
        if injected.is_finite() && bound.is_finite() {
            self.tank_injected_j = injected;
            self.tank_bound_j = bound;
            let excess = injected - bound;
            self.tank_excess_j = Some(self.tank_excess_j.map_or(excess, |e| e.max(excess)));
        }
        if c.elevation_rate > 0.0 {
            self.shrink_s += self.dt;
            self.shrink_start_s.get_or_insert(tick as f64 * self.dt);
        } else if c.elevation_rate < 0.0 {
            self.open_s += self.dt;
            self.open_start_s.get_or_insert(tick as f64 * self.dt);
        }
        let v = Vector3::from(c.velocity);
        let slot = (tick as usize) % RING;
        self.commands[slot] = Some((tick, v, f, c.elevation_rate));
        if let Some((k, _, _, true)) = self.refs[slot]
            && k == tick
        {
            self.felt(&v, &f);
        }
    }

    /// Mean felt force along the operator's push while the DIB blocked it (None if never).
    pub fn feedback_along_push_n(&self) -> Option<f64> {
        (self.feedback_along_push_ticks > 0)
            .then(|| self.feedback_along_push_sum / self.feedback_along_push_ticks as f64)
    }

    /// Closes open intervals and judges the disturbance phases.
    pub fn finish(&mut self) {
        if let Some(t0) = self.dib_open.take() {
            self.dib_intervals.push((t0, self.last_time_s));
        }
        for ph in &mut self.phases {
            ph.recovered = ph.observed
                && ph.settled_position_m <= self.settle_pos
                && ph.settled_orientation_deg <= self.settle_deg;
        }
    }

    pub fn rms_tracking_error_m(&self) -> f64 {
        if self.tracked == 0 {
            0.0
        } else {
            (self.sum_sq / self.tracked as f64).sqrt()
        }
    }

    pub fn dib_active_s(&self) -> f64 {
        self.dib_active_ticks as f64 * self.dt
    }

    pub fn has_goal(&self) -> bool {
        self.goal.is_set()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(p: [f64; 3], tension: f64, t: f64) -> PlantState {
        let mut s = PlantState {
            count: 8,
            time_s: t,
            clearance_payload: f64::MAX,
            ..Default::default()
        };
        s.truth.payload_position = p;
        s.truth.payload_orientation = [1.0, 0.0, 0.0, 0.0];
        s.truth.tension[..8].fill(tension);
        s.clearance_cable[..8].fill(f64::MAX);
        s.clearance_uav[..8].fill(f64::MAX);
        s
    }

    fn reference(p: [f64; 3]) -> Reference {
        Reference {
            count: 8,
            position: p,
            ..Default::default()
        }
    }

    #[test]
    fn the_closest_uavs_are_kept_with_their_pair_and_time() {
        // Two UAVs of the default radius (0.25 m) drift together and apart again.
        let cfg = Config::default();
        let mut o = Outcome::new(&cfg);
        for (k, x) in [1.0, 0.3, 0.7].into_iter().enumerate() {
            let mut s = state([0.0, 0.0, 4.0], 2.0, k as f64 * 1e-3);
            s.truth.uav_position[..8]
                .iter_mut()
                .enumerate()
                .for_each(|(i, p)| *p = [10.0 * i as f64, 0.0, 6.0]);
            s.truth.uav_position[3] = [20.0 + x, 0.0, 6.0];
            s.truth.uav_orientation[..8].fill([1.0, 0.0, 0.0, 0.0]);
            o.on_state(k as u64, &s);
        }
        let (c, t) = o.min_uav_separation.unwrap();
        assert_eq!(c.pair, (2, 3));
        assert!((c.distance + 0.2).abs() < 1e-12, "{c:?}");
        assert!((t - 1e-3).abs() < 1e-12);
    }

    #[test]
    fn each_obstacle_keeps_its_closest_approach() {
        let cfg = Config {
            obstacles: vec![
                acts_config::Obstacle::Sphere {
                    center: [5.0, 0.0, 4.0],
                    radius: 0.5,
                },
                acts_config::Obstacle::Capsule {
                    a: [0.0, 5.0, 0.0],
                    b: [0.0, 5.0, 8.0],
                    radius: 0.2,
                },
            ],
            ..Default::default()
        };
        let mut o = Outcome::new(&cfg);
        for (k, (d0, d1)) in [(2.0, 3.0), (1.5, 3.5), (1.8, 0.9)].into_iter().enumerate() {
            let mut s = state([0.0, 0.0, 4.0], 2.0, k as f64 * 1e-3);
            s.clearance_obstacle.fill([f64::MAX; 3]);
            s.clearance_obstacle[0] = [d0, d0 + 0.1, d0 + 0.2];
            s.clearance_obstacle[1] = [d1, d1 - 0.1, d1 - 0.2];
            o.on_state(k as u64, &s);
        }
        assert_eq!(o.per_obstacle.len(), 2);
        assert_eq!(o.per_obstacle[0].0, "sphere");
        assert_eq!(o.per_obstacle[0].1, [1.5, 1.6, 1.7]);
        assert_eq!(o.per_obstacle[1].0, "capsule");
        assert!((o.per_obstacle[1].1[2] - 0.7).abs() < 1e-12);
    }

    #[test]
    fn rms_error_and_tension_range() {
        let cfg = Config::default();
        let mut o = Outcome::new(&cfg);
        // 3 cm off for half the ticks, exact otherwise: RMS = 0.03 / sqrt(2).
        for k in 0..100u64 {
            let dz = if k % 2 == 0 { 0.03 } else { 0.0 };
            o.on_state(
                k,
                &state([0.0, 0.0, 4.0 + dz], 2.0 + k as f64 * 0.01, k as f64 * 1e-3),
            );
            o.on_reference(k, &reference([0.0, 0.0, 4.0]));
        }
        o.finish();
        assert!((o.rms_tracking_error_m() - 0.03 / 2f64.sqrt()).abs() < 1e-12);
        assert!((o.tension_min_n - 2.01).abs() < 1e-12); // tick 0 is not a measurement
        assert!((o.tension_max_n - 2.99).abs() < 1e-12);
        assert_eq!(o.tracked, 100);
    }

    #[test]
    fn streams_match_by_tick_in_any_order() {
        let cfg = Config::default();
        let mut o = Outcome::new(&cfg);
        o.on_reference(5, &reference([0.0, 0.0, 4.0]));
        assert_eq!(o.tracked, 0);
        o.on_state(4, &state([0.0, 0.0, 4.1], 1.0, 0.004));
        assert_eq!(o.tracked, 0, "a state of another tick must not match");
        o.on_state(5, &state([0.0, 0.0, 4.02], 1.0, 0.005));
        assert_eq!(o.tracked, 1);
        assert!((o.max_position_error_m - 0.02).abs() < 1e-12);
    }

    #[test]
    fn collisions_count_contact_events() {
        let cfg = Config::default();
        let mut o = Outcome::new(&cfg);
        for k in 0..10u64 {
            let mut s = state([0.0; 3], 1.0, 0.0);
            s.collision = (k == 2 || k == 3 || k == 7) as u32;
            o.on_state(k, &s);
        }
        assert_eq!(o.collisions, 2);
        assert_eq!(o.collision_ticks, 3);
    }

    #[test]
    fn disturbance_recovery_is_judged_at_the_settle_window() {
        let mut cfg = Config::default();
        cfg.disturbances.preset = DisturbancePreset::Paper;
        cfg.disturbances.start_s = 1.0;
        cfg.disturbances.phase_s = 1.0;
        cfg.disturbances.gap_s = 5.0;
        let mut o = Outcome::new(&cfg);
        let dt = cfg.plant.dt;
        let n = ((cfg.disturbances.end_s() + 5.0) / dt) as u64 + 2;
        for k in 0..n {
            let t = k as f64 * dt;
            // D1 pushes 10 cm, decays below 2 cm 1.4 s after the end; D2 never comes back.
            let dx = if (1.0..2.0).contains(&t) {
                0.1
            } else if (2.0..7.0).contains(&t) {
                0.1 * (-(t - 2.0) * 1.15).exp()
            } else if t >= 7.0 {
                0.05
            } else {
                0.0
            };
            o.on_state(k, &state([dx, 0.0, 4.0], 2.0, t));
            o.on_reference(k, &reference([0.0, 0.0, 4.0]));
        }
        o.finish();
        let d1 = &o.phases[0];
        assert!(d1.observed && d1.recovered, "{d1:?}");
        assert!((d1.max_position_m - 0.1).abs() < 1e-9);
        // 0.1 exp(-1.15 s) = 0.02 at s = ln(5) / 1.15 = 1.40 s.
        assert!((d1.settle_s - 5f64.ln() / 1.15).abs() < 2e-3, "{d1:?}");
        assert!(!o.phases[1].recovered);
    }

    #[test]
    fn felt_force_during_dib_blocks_is_measured_along_the_push() {
        let cfg = Config::default();
        let mut o = Outcome::new(&cfg);
        for k in 0..10u64 {
            let c = acts_shm_types::HapticCommand {
                velocity: [0.4, 0.0, 0.0],
                feedback_force_world: [-1.5, 0.2, 0.0],
                elevation_rate: if k < 4 { 0.1 } else { 0.0 },
                ..Default::default()
            };
            o.on_command(k, &c);
            let mut r = reference([0.0; 3]);
            r.diag.dib_active_trn = (k >= 5) as u32;
            o.on_reference(k, &r);
        }
        assert_eq!(o.feedback_along_push_ticks, 5);
        assert!((o.feedback_along_push_n().unwrap() + 1.5).abs() < 1e-12);
        assert!((o.shrink_s - 4.0 * cfg.plant.dt).abs() < 1e-12);
        assert!((o.max_feedback_force_n - (1.5f64.powi(2) + 0.04).sqrt()).abs() < 1e-12);
    }

    /// The tank's energy is followed to the last command, and its worst excess kept.
    #[test]
    fn the_energy_into_the_device_is_judged_against_the_tank_bound() {
        let cfg = Config::default();
        let mut o = Outcome::new(&cfg);
        for (k, (inj, bound)) in [(0.0, 0.2), (0.15, 0.25), (0.3, 0.28), (0.3, 0.4)]
            .into_iter()
            .enumerate()
        {
            let c = acts_shm_types::HapticCommand {
                tank_injected_j: inj,
                tank_bound_j: bound,
                ..Default::default()
            };
            o.on_command(k as u64, &c);
        }
        assert_eq!((o.tank_injected_j, o.tank_bound_j), (0.3, 0.4));
        assert!(
            (o.tank_excess_j.unwrap() - 0.02).abs() < 1e-12,
            "{:?}",
            o.tank_excess_j
        );
    }

    #[test]
    fn goal_box_reached_time() {
        let mut cfg = Config::default();
        cfg.goal.position = Some([1.0, 0.0, 4.0]);
        cfg.goal.half_extents = [0.1, 0.1, 0.1];
        let mut o = Outcome::new(&cfg);
        for k in 0..100u64 {
            o.on_state(k, &state([k as f64 * 0.01, 0.0, 4.0], 1.0, k as f64 * 0.1));
        }
        assert!((o.time_to_goal_s.unwrap() - 9.0).abs() < 1e-9);
    }
}
