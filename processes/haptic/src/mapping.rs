//! Operator command mapping, Eq. 46: x_dot_hmn = lambda_HD q (section 4.1.1).
//!
//! The tip position q (m, device frame) is rotated to the world by the orthogonal matrix
//! `axes` (device -> world), passed through a per-axis dead band and scaled per axis:
//! translation mode gives p_dot_hmn (m/s, world), rotation mode gives roll-pitch-yaw rates
//! v_dot_hmn (rad/s; the generator converts them to omega_hmn). A 3-DoF device commands one
//! channel at a time; the other is zero, as in the two runs of section 5. Button 1 = "shrink"
//! (+0.1 rad/s elevation), button 2 = "open" (-0.1 rad/s), button 3 toggles the mode.
//!
//! A mode toggle never makes a jump: the new channel stays zero until the tip is back inside
//! the dead band (a clutch), so a displaced tip is not reinterpreted at once.
//!
//! Also here: the roll-pitch-yaw helpers (R = Rz(psi) Ry(theta) Rx(phi)) the haptic side needs.

use crate::driver::{BUTTON_1, BUTTON_2, BUTTON_3, DeviceState, ParamError, non_negative};
use acts_shm_types::HapticCommand;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// "shrink": raise every cable's elevation (section 5: +0.1 rad/s).
pub const BUTTON_SHRINK: u32 = BUTTON_1;
/// "open": lower the elevations (-0.1 rad/s).
pub const BUTTON_OPEN: u32 = BUTTON_2;
/// Toggles translation / rotation on a 3-DoF device.
pub const BUTTON_MODE: u32 = BUTTON_3;
/// Elevation rate of the two buttons (rad/s, section 5).
pub const ELEVATION_RATE: f64 = 0.1;

/// Which channel the 3 actuated axes command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum Mode {
    /// Axes -> p_dot_hmn.
    #[default]
    Translation = 0,
    /// Axes -> roll-pitch-yaw rates.
    Rotation = 1,
}

impl Mode {
    /// The `HapticCommand::mode` code.
    pub fn code(self) -> u32 {
        self as u32
    }

    pub fn toggled(self) -> Self {
        match self {
            Self::Translation => Self::Rotation,
            Self::Rotation => Self::Translation,
        }
    }
}

/// Parameters of Eq. 46.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingParams {
    /// lambda_HD, translation block: (m/s) per m of tip displacement, per world axis.
    pub translation_scale: Vector3<f64>,
    /// lambda_HD, rotation block: (rad/s) per m, per roll/pitch/yaw.
    pub rotation_scale: Vector3<f64>,
    /// Per-axis dead band around the centre (m): drift and tremor give no command.
    pub dead_band: f64,
    /// Device -> world rotation (orthogonal; a signed permutation for most devices, e.g. the
    /// Omni's y-up frame to z-up).
    pub axes: Matrix3<f64>,
    /// Magnitude of the button elevation rate (rad/s).
    pub elevation_rate: f64,
    /// Mode at start.
    pub initial_mode: Mode,
}

impl Default for MappingParams {
    /// 5 cm of tip travel (beyond a 3 mm dead band) commands 0.47 m/s or 0.19 rad/s: the
    /// speeds of the paper's runs (30 m in ~65 s; 44 deg of yaw in ~30 s) sit mid-range.
    fn default() -> Self {
        Self {
            translation_scale: Vector3::repeat(10.0),
            rotation_scale: Vector3::repeat(4.0),
            dead_band: 0.003,
            axes: Matrix3::identity(),
            elevation_rate: ELEVATION_RATE,
            initial_mode: Mode::Translation,
        }
    }
}

impl MappingParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            let (t, r) = (self.translation_scale[i], self.rotation_scale[i]);
            if !(t.is_finite() && t > 0.0) {
                return Err(ParamError::new(
                    "mapping.translation_scale",
                    t,
                    "must be finite and > 0",
                ));
            }
            if !(r.is_finite() && r > 0.0) {
                return Err(ParamError::new(
                    "mapping.rotation_scale",
                    r,
                    "must be finite and > 0",
                ));
            }
        }
        non_negative("mapping.dead_band", self.dead_band)?;
        non_negative("mapping.elevation_rate", self.elevation_rate)?;
        check_axes("mapping.axes", &self.axes)
    }

    fn scale(&self, mode: Mode) -> &Vector3<f64> {
        match mode {
            Mode::Translation => &self.translation_scale,
            Mode::Rotation => &self.rotation_scale,
        }
    }

    /// Eq. 46 for one channel: device position -> command rate (world axes; m/s or rad/s).
    pub fn rate(&self, mode: Mode, q: &Vector3<f64>) -> Vector3<f64> {
        let d = dead_band(&(self.axes * q), self.dead_band);
        self.scale(mode).component_mul(&d)
    }

    /// Inverse of [`Self::rate`]: the tip position that commands `rate` (what a trained
    /// operator aims for). Zero components stay at the centre.
    pub fn position_for_rate(&self, mode: Mode, rate: &Vector3<f64>) -> Vector3<f64> {
        let s = self.scale(mode);
        let w = Vector3::from_fn(|i, _| {
            let r = rate[i];
            if r == 0.0 {
                0.0
            } else {
                r.signum() * (r.abs() / s[i] + self.dead_band)
            }
        });
        self.axes.transpose() * w
    }
}

/// An orthogonal 3x3 matrix with finite entries.
pub(crate) fn check_axes(field: &'static str, a: &Matrix3<f64>) -> Result<(), ParamError> {
    let err = (a.transpose() * a - Matrix3::identity()).abs().max();
    if err.is_finite() && err < 1e-9 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            err,
            "must be orthogonal (|A^T A - I| < 1e-9)",
        ))
    }
}

/// Per-axis dead band, continuous at its edge: q_i - sign(q_i) db outside, 0 inside.
pub fn dead_band(q: &Vector3<f64>, db: f64) -> Vector3<f64> {
    q.map(|x| {
        if x > db {
            x - db
        } else if x < -db {
            x + db
        } else {
            0.0
        }
    })
}

/// Elevation rate from the buttons: shrink +, open -, both or none 0.
pub fn elevation_rate(buttons: u32, rate: f64) -> f64 {
    match (buttons & BUTTON_SHRINK != 0, buttons & BUTTON_OPEN != 0) {
        (true, false) => rate,
        (false, true) => -rate,
        _ => 0.0,
    }
}

/// Stateful Eq. 46 mapper (mode toggle and clutch). No allocation per call.
#[derive(Debug, Clone)]
pub struct CommandMapper {
    p: MappingParams,
    mode: Mode,
    prev_buttons: u32,
    /// After a toggle: the axes give zero until the tip re-enters the dead band.
    clutched: bool,
}

impl CommandMapper {
    pub fn new(p: MappingParams) -> Result<Self, ParamError> {
        p.validate()?;
        Ok(Self {
            mode: p.initial_mode,
            p,
            prev_buttons: 0,
            clutched: false,
        })
    }

    pub fn params(&self) -> &MappingParams {
        &self.p
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// True while a toggle waits for the tip to come back to the centre.
    pub fn clutched(&self) -> bool {
        self.clutched
    }

    /// Maps one valid device sample to the command (device_ok = 1; feedback_force is left
    /// zero for the caller to fill).
    pub fn map(&mut self, s: &DeviceState) -> HapticCommand {
        let rising = s.buttons & !self.prev_buttons;
        self.prev_buttons = s.buttons;
        if rising & BUTTON_MODE != 0 {
            self.mode = self.mode.toggled();
            self.clutched = true;
        }
        let mut rate = self.p.rate(self.mode, &s.position);
        if self.clutched {
            if rate == Vector3::zeros() {
                self.clutched = false;
            } else {
                rate = Vector3::zeros();
            }
        }
        let mut c = HapticCommand {
            elevation_rate: elevation_rate(s.buttons, self.p.elevation_rate),
            mode: self.mode.code(),
            buttons: s.buttons,
            device_ok: 1,
            ..Default::default()
        };
        match self.mode {
            Mode::Translation => c.velocity = rate.into(),
            Mode::Rotation => c.rpy_rate = rate.into(),
        }
        c
    }

    /// Forgets button history and any clutch (after a reconnect).
    pub fn reset(&mut self) {
        self.prev_buttons = 0;
        self.clutched = false;
    }
}

/// Roll-pitch-yaw (phi, theta, psi) of a `[w, x, y, z]` quaternion, R = Rz Ry Rx.
/// A zero or non-finite quaternion gives NaNs, which callers check.
pub fn rpy_from_quaternion(q: &[f64; 4]) -> Vector3<f64> {
    let n = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = n.norm();
    if !(norm.is_finite() && norm > 1e-12) {
        return Vector3::repeat(f64::NAN);
    }
    let (r, p, y) = UnitQuaternion::from_quaternion(n).euler_angles();
    Vector3::new(r, p, y)
}

/// E(v): omega (world) = E(v) v_dot for R = Rz(psi) Ry(theta) Rx(phi).
pub fn world_rate_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    let (st, ct) = v.y.sin_cos();
    let (sp, cp) = v.z.sin_cos();
    Matrix3::new(cp * ct, -sp, 0.0, sp * ct, cp, 0.0, -st, 0.0, 1.0)
}

/// omega = E(v) v_dot (section 4.1.1).
pub fn world_rates_from_rpy_rates(v: &Vector3<f64>, v_dot: &Vector3<f64>) -> Vector3<f64> {
    world_rate_matrix(v) * v_dot
}

/// v_dot = E(v)^-1 omega; None near gimbal lock (|cos theta| < 1e-6).
pub fn rpy_rates_from_world_rates(v: &Vector3<f64>, omega: &Vector3<f64>) -> Option<Vector3<f64>> {
    let (st, ct) = v.y.sin_cos();
    if ct.abs() < 1e-6 {
        return None;
    }
    let (sp, cp) = v.z.sin_cos();
    // Closed-form inverse of E(v).
    let phi_d = (cp * omega.x + sp * omega.y) / ct;
    let theta_d = -sp * omega.x + cp * omega.y;
    let psi_d = omega.z + st * phi_d;
    Some(Vector3::new(phi_d, theta_d, psi_d))
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(q: Vector3<f64>, buttons: u32) -> DeviceState {
        DeviceState {
            position: q,
            buttons,
            ..Default::default()
        }
    }

    #[test]
    fn eq46_scales_each_axis_past_the_dead_band() {
        let p = MappingParams {
            translation_scale: Vector3::new(10.0, 5.0, 2.0),
            ..Default::default()
        };
        let mut m = CommandMapper::new(p).unwrap();
        let c = m.map(&state(Vector3::new(0.053, -0.023, 0.002), 0));
        // (0.053 - 0.003) * 10 = 0.5 m/s; (-0.023 + 0.003) * 5 = -0.1; z inside the dead band.
        assert!((c.velocity[0] - 0.5).abs() < 1e-12);
        assert!((c.velocity[1] + 0.1).abs() < 1e-12);
        assert_eq!(c.velocity[2], 0.0);
        assert_eq!(c.rpy_rate, [0.0; 3]);
        assert_eq!((c.mode, c.device_ok), (0, 1));
    }

    #[test]
    fn axes_rotate_device_to_world() {
        // Omni frame: x right, y up, z toward the user -> world x = -z_dev, y = -x_dev, z = y_dev.
        let axes = Matrix3::new(0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let p = MappingParams {
            axes,
            dead_band: 0.0,
            ..Default::default()
        };
        let mut m = CommandMapper::new(p.clone()).unwrap();
        let c = m.map(&state(Vector3::new(0.0, 0.02, -0.01), 0));
        assert!((c.velocity[0] - 0.1).abs() < 1e-12); // pushing away from the user: +x
        assert!((c.velocity[2] - 0.2).abs() < 1e-12); // lifting: up
        let q = p.position_for_rate(Mode::Translation, &Vector3::new(0.1, 0.0, 0.2));
        assert!((q - Vector3::new(0.0, 0.02, -0.01)).norm() < 1e-12);
        let bad = MappingParams {
            axes: Matrix3::identity() * 2.0,
            ..Default::default()
        };
        assert_eq!(CommandMapper::new(bad).unwrap_err().field, "mapping.axes");
    }

    #[test]
    fn rotation_mode_zeroes_translation_and_toggle_clutches() {
        let mut m = CommandMapper::new(MappingParams::default()).unwrap();
        let q = Vector3::new(0.0, 0.0, 0.053);
        assert!((m.map(&state(q, 0)).velocity[2] - 0.5).abs() < 1e-12);
        // Press the mode button with the tip displaced: no jump, both channels zero.
        let c = m.map(&state(q, BUTTON_MODE));
        assert_eq!((c.mode, c.velocity, c.rpy_rate), (1, [0.0; 3], [0.0; 3]));
        assert!(m.clutched());
        let c = m.map(&state(q, 0));
        assert_eq!(c.rpy_rate, [0.0; 3]);
        // Back to the centre releases the clutch; then z commands yaw: 0.05 m * 4 = 0.2 rad/s.
        m.map(&state(Vector3::zeros(), 0));
        let c = m.map(&state(q, 0));
        assert!((c.rpy_rate[2] - 0.2).abs() < 1e-12);
        assert_eq!(c.velocity, [0.0; 3]);
        // Holding the button does not toggle again (edge triggered).
        m.map(&state(q, BUTTON_MODE));
        m.map(&state(q, BUTTON_MODE));
        assert_eq!(m.mode(), Mode::Translation);
    }

    #[test]
    fn buttons_give_plus_minus_point_one() {
        let mut m = CommandMapper::new(MappingParams::default()).unwrap();
        let z = Vector3::zeros();
        assert_eq!(m.map(&state(z, BUTTON_SHRINK)).elevation_rate, 0.1);
        assert_eq!(m.map(&state(z, BUTTON_OPEN)).elevation_rate, -0.1);
        assert_eq!(
            m.map(&state(z, BUTTON_SHRINK | BUTTON_OPEN)).elevation_rate,
            0.0
        );
        assert_eq!(m.map(&state(z, BUTTON_SHRINK)).buttons, BUTTON_SHRINK);
    }

    #[test]
    fn rpy_helpers_agree_with_the_rotation() {
        let v = Vector3::new(0.2, -0.3, 0.77);
        let q = UnitQuaternion::from_euler_angles(v.x, v.y, v.z);
        let c = q.coords; // [x, y, z, w]
        let back = rpy_from_quaternion(&[c.w, c.x, c.y, c.z]);
        assert!((back - v).norm() < 1e-12);
        // omega from a finite difference of R(v + v_dot dt) R(v)^T.
        let v_dot = Vector3::new(0.1, -0.05, 0.3);
        let dt = 1e-7;
        let r0 = UnitQuaternion::from_euler_angles(v.x, v.y, v.z);
        let w = v + v_dot * dt;
        let r1 = UnitQuaternion::from_euler_angles(w.x, w.y, w.z);
        let omega_fd = (r1 * r0.inverse()).scaled_axis() / dt;
        let omega = world_rates_from_rpy_rates(&v, &v_dot);
        assert!((omega - omega_fd).norm() < 1e-6, "{omega} vs {omega_fd}");
        let back = rpy_rates_from_world_rates(&v, &omega).unwrap();
        assert!((back - v_dot).norm() < 1e-12);
        assert!(
            rpy_rates_from_world_rates(
                &Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0),
                &omega
            )
            .is_none()
        );
        assert!(rpy_from_quaternion(&[0.0; 4]).x.is_nan());
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
    }
}
