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
//! The roll-pitch-yaw helpers are re-exported from [`crate::attitude`].

pub use crate::attitude::{
    rpy_from_quaternion, rpy_rates_from_world_rates, world_rate_matrix, world_rates_from_rpy_rates,
    wrap_angle,
};
use crate::driver::{BUTTON_1, BUTTON_2, BUTTON_3, DeviceState};
use crate::param::{ParamError, non_negative};
use acts_shm_types::HapticCommand;
use nalgebra::{Matrix3, Vector3};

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
}
