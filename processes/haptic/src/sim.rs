//! `SimDevice`: a simulated force-feedback device, Eq. 45 with gravity compensation,
//!   B q_ddot + C q_dot = tau_HD + f_HD,
//! with B = diag(mass) (kg), C = diag(friction) (N s/m, viscous), and the workspace box as stiff
//! unilateral spring-damper walls. Device frame, SI units; tau_HD is the force written by the
//! host (saturated at the device's max force), f_HD the hand's force from the held
//! [`VirtualOperator`] (or a force set by a test). Semi-implicit Euler at `dt` (1 kHz): each
//! `read` integrates one period, as a hardware device is sampled once per servo tick.
//!
//! Its force cutoff is a flag: while the watchdog has cut it, tau_HD is zero for the dynamics,
//! for the operator's hand and in [`SimDevice::rendered_force`], whatever was written.

use crate::driver::{
    CutoffFlag, DeviceInfo, DeviceState, DeviceStatus, DriverError, ForceCutoff, HapticDriver,
    OpenError, saturate,
};
use crate::operator::VirtualOperator;
use crate::param::{ParamError, non_negative, positive};
use crate::seen::SeenPayload;
use nalgebra::Vector3;
use std::sync::Arc;

/// Parameters of the simulated device.
#[derive(Debug, Clone, PartialEq)]
pub struct SimParams {
    /// Integration period (s).
    pub dt: f64,
    /// Diagonal of B (kg per axis).
    pub mass: Vector3<f64>,
    /// Diagonal of C: viscous friction (N s/m).
    pub friction: Vector3<f64>,
    /// Wall stiffness (N/m) and damping (N s/m) outside the workspace box.
    pub wall_stiffness: f64,
    pub wall_damping: f64,
    /// Tip position at start (m).
    pub initial_position: Vector3<f64>,
    /// Name and limits reported by `info` (workspace = the walls, max_force = saturation).
    pub info: DeviceInfo,
}

impl Default for SimParams {
    /// 0.1 kg and 0.05 N s/m per axis; 3000 N/m walls (critically damped-ish with 5 N s/m,
    /// w dt = 0.17 at 1 kHz: stable for semi-implicit Euler); an Omni-like workspace and force.
    fn default() -> Self {
        Self {
            dt: 1e-3,
            mass: Vector3::repeat(0.1),
            friction: Vector3::repeat(0.05),
            wall_stiffness: 3000.0,
            wall_damping: 5.0,
            initial_position: Vector3::zeros(),
            info: DeviceInfo::phantom_omni_like("acts simulated device (Omni-like)"),
        }
    }
}

impl SimParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("sim.dt", self.dt)?;
        for i in 0..3 {
            positive("sim.mass", self.mass[i])?;
            non_negative("sim.friction", self.friction[i])?;
            if !self.initial_position[i].is_finite() {
                return Err(ParamError::new(
                    "sim.initial_position",
                    self.initial_position[i],
                    "must be finite",
                ));
            }
            // Stability of semi-implicit Euler on the wall spring: w dt < 2 (keep < 1).
            let w_dt = (self.wall_stiffness / self.mass[i]).sqrt() * self.dt;
            if w_dt >= 1.0 {
                return Err(ParamError::new(
                    "sim.wall_stiffness",
                    self.wall_stiffness,
                    "too stiff for dt and mass (needs sqrt(k/m) dt < 1)",
                ));
            }
        }
        positive("sim.wall_stiffness", self.wall_stiffness)?;
        non_negative("sim.wall_damping", self.wall_damping)?;
        self.info.validate()
    }
}

/// The simulated device (see the module doc).
#[derive(Debug)]
pub struct SimDevice {
    p: SimParams,
    q: Vector3<f64>,
    q_dot: Vector3<f64>,
    /// tau_HD as written (saturated); rendered unless cut.
    tau: Vector3<f64>,
    cutoff: Arc<CutoffFlag>,
    /// f_HD used when there is no operator.
    fixed_hand_force: Vector3<f64>,
    buttons: u32,
    operator: Option<VirtualOperator>,
    seen: Option<SeenPayload>,
    steps: u64,
    open: bool,
    last_hand_force: Vector3<f64>,
}

impl SimDevice {
    /// A device nobody holds (f_HD from [`Self::set_hand_force`]).
    pub fn new(p: SimParams) -> Result<Self, ParamError> {
        p.validate()?;
        Ok(Self {
            q: p.initial_position,
            p,
            q_dot: Vector3::zeros(),
            tau: Vector3::zeros(),
            cutoff: Arc::default(),
            fixed_hand_force: Vector3::zeros(),
            buttons: 0,
            operator: None,
            seen: None,
            steps: 0,
            open: false,
            last_hand_force: Vector3::zeros(),
        })
    }

    /// A device held by a virtual operator (f_HD and buttons from it). Its dt must match.
    pub fn with_operator(p: SimParams, op: VirtualOperator) -> Result<Self, ParamError> {
        if (op.params().dt - p.dt).abs() > 1e-12 {
            return Err(ParamError::new(
                "operator.dt",
                op.params().dt,
                "must equal sim.dt",
            ));
        }
        let mut d = Self::new(p)?;
        d.operator = Some(op);
        Ok(d)
    }

    /// f_HD for a device without an operator (N, device frame).
    pub fn set_hand_force(&mut self, f: Vector3<f64>) {
        self.fixed_hand_force = f;
    }

    /// Buttons for a device without an operator.
    pub fn set_buttons(&mut self, b: u32) {
        self.buttons = b;
    }

    pub fn operator(&self) -> Option<&VirtualOperator> {
        self.operator.as_ref()
    }

    pub fn position(&self) -> Vector3<f64> {
        self.q
    }

    pub fn velocity(&self) -> Vector3<f64> {
        self.q_dot
    }

    /// tau_HD currently rendered (N): zero while the watchdog has cut it.
    pub fn rendered_force(&self) -> Vector3<f64> {
        if self.cutoff.is_cut() {
            Vector3::zeros()
        } else {
            self.tau
        }
    }

    /// f_HD of the last step (N).
    pub fn hand_force(&self) -> Vector3<f64> {
        self.last_hand_force
    }

    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.p.dt
    }

    /// Wall force: unilateral spring-damper outside the box, never pulling outward.
    fn wall_force(&self) -> Vector3<f64> {
        let h = &self.p.info.workspace_half_extents;
        Vector3::from_fn(|i, _| {
            let (q, v) = (self.q[i], self.q_dot[i]);
            let pen = q.abs() - h[i];
            if pen <= 0.0 {
                return 0.0;
            }
            let f = -q.signum() * self.p.wall_stiffness * pen - self.p.wall_damping * v;
            if f * q.signum() > 0.0 { 0.0 } else { f }
        })
    }

    /// Integrates one period of Eq. 45 (semi-implicit Euler).
    pub fn step(&mut self) {
        let tau = self.rendered_force();
        let f_hd = match self.operator.as_mut() {
            Some(op) => {
                let a = op.step(&self.q, &self.q_dot, &tau, self.seen.take().as_ref());
                self.buttons = a.buttons;
                if let Some(q) = a.tip_held_at {
                    // A restart joined a session under way: the hand holds the tip there.
                    self.q = q;
                    self.q_dot = Vector3::zeros();
                }
                a.hand_force
            }
            None => self.fixed_hand_force,
        };
        self.last_hand_force = f_hd;
        let f = tau + f_hd + self.wall_force() - self.p.friction.component_mul(&self.q_dot);
        let q_ddot = f.component_div(&self.p.mass);
        self.q_dot += q_ddot * self.p.dt;
        self.q += self.q_dot * self.p.dt;
        self.steps += 1;
    }

    fn state(&self) -> DeviceState {
        DeviceState {
            position: self.q,
            velocity: self.q_dot,
            buttons: self.buttons,
            timestamp_ns: (self.steps as f64 * self.p.dt * 1e9).round() as u64,
        }
    }
}

impl HapticDriver for SimDevice {
    fn open(&mut self) -> Result<(), OpenError> {
        self.open = true;
        Ok(())
    }

    fn close(&mut self) -> Result<(), DriverError> {
        self.open = false;
        self.tau = Vector3::zeros();
        Ok(())
    }

    fn read(&mut self) -> Result<DeviceState, DriverError> {
        if !self.open {
            return Err(DriverError::NotOpen);
        }
        self.step();
        Ok(self.state())
    }

    fn write_force(&mut self, force: &Vector3<f64>) -> Result<(), DriverError> {
        if !self.open {
            return Err(DriverError::NotOpen);
        }
        if !force.iter().all(|x| x.is_finite()) {
            self.tau = Vector3::zeros();
            return Err(DriverError::InvalidArgument);
        }
        self.tau = saturate(force, self.p.info.max_force);
        Ok(())
    }

    fn info(&self) -> DeviceInfo {
        self.p.info.clone()
    }

    fn status(&self) -> DeviceStatus {
        if self.open {
            DeviceStatus::OK
        } else {
            DeviceStatus::CLOSED
        }
    }

    fn show_payload(&mut self, seen: &SeenPayload) {
        self.seen = Some(*seen);
    }

    fn force_cutoff(&self) -> Option<Arc<dyn ForceCutoff>> {
        Some(self.cutoff.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::OperatorParams;

    fn frictionless() -> SimParams {
        SimParams {
            friction: Vector3::zeros(),
            ..Default::default()
        }
    }

    #[test]
    fn constant_force_accelerates_at_f_over_m() {
        let mut d = SimDevice::new(frictionless()).unwrap();
        d.open().unwrap();
        d.set_hand_force(Vector3::new(0.5, 0.0, 0.0));
        let mut s = d.read().unwrap();
        for _ in 0..99 {
            s = d.read().unwrap();
        }
        // a = F / m = 0.5 / 0.1 = 5 m/s^2: after 0.1 s, v = 0.5 m/s exactly (Euler on a
        // constant force), x = a dt^2 n(n+1)/2 = 0.02525 m (0.025 m continuous, 1% apart).
        assert!((s.velocity.x - 0.5).abs() < 1e-12);
        assert!((s.position.x - 0.02525).abs() < 1e-12);
        assert_eq!(s.velocity.y, 0.0);
        assert_eq!(s.timestamp_ns, 100_000_000);
        // The rendered force adds to the hand's: -0.5 N cancels it, v stays 0.5 m/s.
        d.write_force(&Vector3::new(-0.5, 0.0, 0.0)).unwrap();
        let s = d.read().unwrap();
        assert!((s.velocity.x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn friction_decays_velocity_as_exp_minus_c_over_m() {
        let p = SimParams {
            friction: Vector3::repeat(0.2),
            ..Default::default()
        };
        let mut d = SimDevice::new(p).unwrap();
        d.open().unwrap();
        d.set_hand_force(Vector3::new(0.0, 0.1, 0.0));
        // Terminal speed F / c = 0.5 m/s; time constant m / c = 0.5 s. Walls at 0.06 m stop it
        // first, so check the rise: v(0.1 s) = 0.5 (1 - e^{-0.2}) = 0.0906 m/s.
        let mut s = d.read().unwrap();
        for _ in 0..99 {
            s = d.read().unwrap();
        }
        assert!((s.velocity.y - 0.0906).abs() < 5e-4, "{}", s.velocity.y);
    }

    #[test]
    fn walls_hold_the_tip_at_f_over_k_beyond_the_workspace() {
        let mut d = SimDevice::new(SimParams::default()).unwrap();
        d.open().unwrap();
        d.set_hand_force(Vector3::new(1.5, 0.0, 0.0));
        for _ in 0..3000 {
            d.read().unwrap();
        }
        // Equilibrium: 0.08 m + 1.5 N / 3000 N/m = 0.0805 m, at rest.
        assert!((d.position().x - 0.0805).abs() < 1e-6, "{}", d.position().x);
        assert!(d.velocity().x.abs() < 1e-6);
        // Released, the wall pushes it back in and then lets go (never pulls).
        d.set_hand_force(Vector3::zeros());
        for _ in 0..200 {
            d.read().unwrap();
        }
        assert!(d.position().x < 0.08 && d.velocity().x < 0.0);
    }

    #[test]
    fn force_is_saturated_and_nan_refused() {
        let mut d = SimDevice::new(frictionless()).unwrap();
        assert_eq!(d.read(), Err(DriverError::NotOpen));
        assert_eq!(d.status(), DeviceStatus::CLOSED);
        d.open().unwrap();
        d.write_force(&Vector3::new(0.0, 0.0, 10.0)).unwrap();
        assert!((d.rendered_force().z - 3.3).abs() < 1e-12);
        assert_eq!(
            d.write_force(&Vector3::new(f64::NAN, 0.0, 0.0)),
            Err(DriverError::InvalidArgument)
        );
        assert_eq!(d.rendered_force(), Vector3::zeros());
        assert_eq!(d.info().max_force, 3.3);
        let bad = SimParams {
            wall_stiffness: 1e6,
            ..Default::default()
        };
        assert_eq!(SimDevice::new(bad).unwrap_err().field, "sim.wall_stiffness");
    }

    #[test]
    fn a_cut_force_is_neither_rendered_nor_felt() {
        let mut d = SimDevice::new(frictionless()).unwrap();
        d.open().unwrap();
        let cutoff = d.force_cutoff().unwrap();
        d.write_force(&Vector3::new(0.5, 0.0, 0.0)).unwrap();
        cutoff.cut();
        assert_eq!(d.rendered_force(), Vector3::zeros());
        // Nobody holds it, no friction: without the force it stays at rest, even if written.
        for _ in 0..50 {
            d.read().unwrap();
        }
        d.write_force(&Vector3::new(0.5, 0.0, 0.0)).unwrap();
        for _ in 0..50 {
            d.read().unwrap();
        }
        assert_eq!(
            (d.position(), d.velocity()),
            (Vector3::zeros(), Vector3::zeros())
        );
        // Restored, the written force acts again: 5 m/s^2 for 0.1 s.
        cutoff.restore();
        assert_eq!(d.rendered_force().x, 0.5);
        let mut s = d.read().unwrap();
        for _ in 0..99 {
            s = d.read().unwrap();
        }
        assert!((s.velocity.x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn held_by_the_operator_the_tip_settles_at_its_target_minus_f_over_k() {
        let op = VirtualOperator::new(OperatorParams::translation(vec![Vector3::new(
            50.0, 0.0, 0.0,
        )]))
        .unwrap();
        let mut d = SimDevice::with_operator(SimParams::default(), op).unwrap();
        d.open().unwrap();
        let seen = SeenPayload::default();
        for _ in 0..2000 {
            d.show_payload(&seen);
            d.read().unwrap();
        }
        // Target 0.043 m (0.4 m/s commanded); with no rendered force the tip sits there less
        // the friction drag (zero at rest).
        assert!((d.position().x - 0.043).abs() < 1e-4, "{}", d.position().x);
        // A rendered -1 N pushes the hand back by 1 N / 300 N/m = 3.3 mm.
        d.write_force(&Vector3::new(-1.0, 0.0, 0.0)).unwrap();
        for _ in 0..2000 {
            d.show_payload(&seen);
            d.read().unwrap();
        }
        assert!(
            (d.position().x - (0.043 - 1.0 / 300.0)).abs() < 1e-4,
            "{}",
            d.position().x
        );
        // 2.3 s of a still payload while pushing: it holds "shrink".
        assert_eq!(d.read().unwrap().buttons, crate::mapping::BUTTON_SHRINK);
    }

    /// The whole haptic side in closed loop with a toy transport: the payload follows the
    /// DIB-filtered command through a 0.3 s lag (input shaping); a passage at x in [4, 12] m
    /// (half-width 1.2 m) blocks the formation while its half-width 2 cos(eta) + 0.28 m is
    /// larger, i.e. until eta >= 1.09 rad from the nominal 40 deg (0.698 rad); the plant
    /// state reaches the haptic loop 20 ms late.
    #[test]
    fn virtual_operator_pushes_shrinks_passes_and_opens() {
        use crate::feedback::FeedbackParams;
        use crate::mapping::MappingParams;
        use crate::operator::OperatorPhase;
        use crate::safety::{HapticLoop, SafetyParams};
        use acts_shm_types::SystemState;

        let goal = Vector3::new(25.0, 0.0, 0.0);
        let op = VirtualOperator::new(OperatorParams::translation(vec![goal])).unwrap();
        let mut dev = SimDevice::with_operator(SimParams::default(), op).unwrap();
        dev.open().unwrap();
        let mut l = HapticLoop::new(
            dev,
            MappingParams::default(),
            FeedbackParams::default(),
            SafetyParams::default(),
        )
        .unwrap();
        let (dt, eta0) = (1e-3, 40f64.to_radians());
        let (mut x, mut v, mut eta) = (0.0, 0.0, eta0);
        let mut history = vec![(0.0, 0.0); 20];
        let (mut block_force_min, mut block_force_max) = (f64::MAX, f64::MIN);
        let mut blocked_s = 0.0;
        let mut max_eta = eta0;
        let (mut block_start, mut shrink_start, mut goal_t) = (None, None, None);
        for k in 0..90_000 {
            let t = k as f64 * dt;
            let (xd, vd) = history[k % 20]; // 20 ms old
            history[k % 20] = (x, v);
            let plant = SystemState {
                payload_position: [xd, 0.0, 0.0],
                payload_velocity: [vd, 0.0, 0.0],
                payload_orientation: [1.0, 0.0, 0.0, 0.0],
                ..Default::default()
            };
            let out = l.cycle(Some(&plant), Some(0.001));
            assert_eq!(out.fault, None);
            let cmd = out.command;
            eta = (eta + cmd.elevation_rate * dt).clamp(0.3, 1.3);
            max_eta = max_eta.max(eta);
            let too_wide = 2.0 * eta.cos() + 0.28 > 1.2;
            let dib = (4.0..=12.0).contains(&x) && too_wide && cmd.velocity[0] > 0.0;
            let v_dib = if dib { 0.0 } else { cmd.velocity[0] };
            if dib {
                block_start.get_or_insert(t);
            }
            if cmd.elevation_rate > 0.0 {
                shrink_start.get_or_insert(t);
            }
            if (x - goal.x).abs() < 0.5 {
                goal_t.get_or_insert(t);
            }
            if dib && v.abs() < 0.01 && cmd.velocity[0] > 0.2 {
                blocked_s += dt;
                block_force_min = block_force_min.min(out.force.x);
                block_force_max = block_force_max.max(out.force.x);
            }
            v += (v_dib - v) * dt / 0.3;
            x += v * dt;
        }
        let op = l.driver().operator().unwrap();
        // Blocked at the entrance, the device pushes back along -x while it pushes +x: about
        // -k2 * 0.4 m/s / (1 + k2 lambda / K_hand) = -1.6 / 1.13 = -1.41 N.
        assert!(blocked_s > 1.0, "blocked {blocked_s} s");
        assert!(
            block_force_max < -1.2 && block_force_min > -1.65,
            "{block_force_min}..{block_force_max}"
        );
        // It reacted like the paper's person: "shrink" 1 s (block_time) + the payload's stop
        // (0.3 s lag) + what it sees late (0.25 s + its rate window) after the block.
        let reaction = shrink_start.unwrap() - block_start.unwrap();
        assert!(
            (1.3..2.5).contains(&reaction),
            "shrink {reaction} s after the block"
        );
        // It shrank past the 0.39 rad the passage needs, then opened as long as it shrank.
        assert!(max_eta > 1.09 && max_eta < 1.25, "max elevation {max_eta}");
        assert!((op.open_time() - op.shrink_time()).abs() < 2e-3);
        assert!((eta - eta0).abs() < 2e-3, "final elevation {eta}");
        // And reached the goal.
        assert_eq!(op.phase(), OperatorPhase::Done);
        assert!((x - goal.x).abs() < 0.5, "payload at {x}");
        // 25 m at 0.4 m/s is 62.5 s, plus ~6.5 s at the entrance.
        assert!(
            (60.0..75.0).contains(&goal_t.unwrap()),
            "goal at {:?} s",
            goal_t
        );
        let tank = l.feedback().tank();
        assert!(tank.injected() <= tank.bound());
        assert_eq!(l.safety().counts().write_errors, 0);
    }
}
