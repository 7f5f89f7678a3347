//! Haptic device driver interface, shaped after CHAI3D's `cGenericHapticDevice`, OpenHaptics
//! HD and the Force Dimension SDK: open/close, a per-cycle read of the tip state and write of
//! the tip force, the device's limits and its status.
//!
//! Frames and units: everything is in the DEVICE frame (the vendor's tip frame; the mapping
//! rotates it to the world): position q (m) from the workspace centre, velocity q_dot (m/s),
//! force on the tip (N, positive along the device axes). Buttons are a bit mask, bit i is button
//! i+1. Timestamps are the device's own monotonic clock (ns).
//!
//! Per-cycle methods (`read`, `write_force`, `status`) do not allocate: errors are fixed codes
//! ([`DriverError`]); strings appear only in `open` and `info`.

pub use crate::param::ParamError;
use crate::param::positive;
use crate::seen::SeenPayload;
use nalgebra::Vector3;
use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Button bit masks (bit i = button i+1, as on the Phantom Omni stylus).
pub const BUTTON_1: u32 = 1 << 0;
pub const BUTTON_2: u32 = 1 << 1;
pub const BUTTON_3: u32 = 1 << 2;

/// Tip state sampled once per cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceState {
    /// q: tip position in the device frame (m), 0 at the workspace centre.
    pub position: Vector3<f64>,
    /// q_dot (m/s).
    pub velocity: Vector3<f64>,
    /// Button bit mask.
    pub buttons: u32,
    /// Device clock at the sample (ns).
    pub timestamp_ns: u64,
}

/// Per-cycle error codes (fixed size, no allocation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriverError {
    /// `read`/`write_force` before `open` or after `close`.
    NotOpen,
    /// The device is unplugged or stopped answering.
    Disconnected,
    /// A non-finite force or a bad argument was refused.
    InvalidArgument,
    /// A vendor error code (e.g. an HDErrorInfo code or a dhd error number).
    Device(i32),
}

impl fmt::Display for DriverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotOpen => write!(f, "device not open"),
            Self::Disconnected => write!(f, "device disconnected"),
            Self::InvalidArgument => write!(f, "invalid argument"),
            Self::Device(c) => write!(f, "device error code {c}"),
        }
    }
}

impl std::error::Error for DriverError {}

/// Why the device does not render forces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ForceDisabledReason {
    NotOpen,
    Disconnected,
    /// The device's own protection (velocity or force limit, e.g. dhd's safety mode).
    DeviceSafety,
    /// Motor thermal protection.
    Overheat,
    /// The host switched forces off.
    Host,
    /// A device error, see [`DeviceStatus::error`].
    Error,
}

/// Status of the device, cheap to query every cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceStatus {
    pub connected: bool,
    /// Last error, if any.
    pub error: Option<DriverError>,
    pub force_enabled: bool,
    pub force_disabled_reason: Option<ForceDisabledReason>,
}

impl DeviceStatus {
    /// Open, connected, forces on.
    pub const OK: Self = Self {
        connected: true,
        error: None,
        force_enabled: true,
        force_disabled_reason: None,
    };
    /// Not open yet (or closed).
    pub const CLOSED: Self = Self {
        connected: false,
        error: Some(DriverError::NotOpen),
        force_enabled: false,
        force_disabled_reason: Some(ForceDisabledReason::NotOpen),
    };
}

/// Static description of a device.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceInfo {
    pub name: String,
    /// 3 (e.g. Phantom Omni, Novint Falcon) or 6 (e.g. sigma.7, Phantom Premium 6DoF).
    pub actuated_axes: u32,
    /// Half extents of the usable workspace box around the centre (m, device frame).
    pub workspace_half_extents: Vector3<f64>,
    /// Peak force the device can render (N).
    pub max_force: f64,
    /// Highest closed-loop stiffness the device renders stably (N/m).
    pub max_stiffness: f64,
}

impl DeviceInfo {
    /// A Phantom Omni-like 3-DoF device: 160 x 120 x 70 mm workspace, 3.3 N peak force,
    /// 1.02 N/mm stiffness (lowest axis), from the Geomagic Touch/Omni data sheet.
    pub fn phantom_omni_like(name: &str) -> Self {
        Self {
            name: name.to_string(),
            actuated_axes: 3,
            workspace_half_extents: Vector3::new(0.08, 0.06, 0.035),
            max_force: 3.3,
            max_stiffness: 1020.0,
        }
    }

    /// Checks the numbers a driver reported.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.actuated_axes != 3 && self.actuated_axes != 6 {
            return Err(ParamError::new(
                "info.actuated_axes",
                self.actuated_axes as f64,
                "must be 3 or 6",
            ));
        }
        for i in 0..3 {
            let h = self.workspace_half_extents[i];
            if !(h.is_finite() && h > 0.0) {
                return Err(ParamError::new(
                    "info.workspace_half_extents",
                    h,
                    "must be finite and > 0",
                ));
            }
        }
        positive("info.max_force", self.max_force)?;
        positive("info.max_stiffness", self.max_stiffness)
    }
}

/// `open` failed: the driver's message (and the vendor code when there is one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OpenError {
    pub code: Option<i32>,
    pub message: String,
}

impl fmt::Display for OpenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.code {
            Some(c) => write!(f, "{} (code {c})", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for OpenError {}

/// Switches a device's force off from another thread, while a call on the driver may be
/// stuck: the [`crate::watchdog`]'s way to reach the device. What a driver needs for it:
/// something that zeroes the force without waiting for the stuck call, e.g. a flag its own servo
/// loop checks (an OpenHaptics scheduler callback, a plugin's device thread) or a force disable
/// of the SDK that may be called from another thread. A device-side watchdog (Force Dimension's
/// `dhdSetWatchdog`) is the backstop for a process that dies or stops altogether.
pub trait ForceCutoff: Send + Sync {
    /// Render zero force now and until [`Self::restore`], whatever is written meanwhile. Called
    /// from the watchdog thread concurrently with any driver call, possibly again before a
    /// restore: must not wait for the driver, block or allocate.
    fn cut(&self);
    /// Render the written force again. Called by the loop after it has written zero.
    fn restore(&self);
}

/// A [`ForceCutoff`] that is a flag: the driver renders zero while [`Self::is_cut`].
#[derive(Debug, Default)]
pub struct CutoffFlag(AtomicBool);

impl CutoffFlag {
    pub fn is_cut(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

impl ForceCutoff for CutoffFlag {
    fn cut(&self) {
        self.0.store(true, Ordering::Release);
    }
    fn restore(&self) {
        self.0.store(false, Ordering::Release);
    }
}

/// A force-feedback device. One `read` per cycle advances the device's sample (a hardware
/// device is sampled by its servo loop; the simulated one integrates one period).
pub trait HapticDriver {
    /// Connects and enables forces. May allocate.
    fn open(&mut self) -> Result<(), OpenError>;
    /// Zeroes the force and disconnects. Idempotent.
    fn close(&mut self) -> Result<(), DriverError>;
    /// Latest tip state. No allocation.
    fn read(&mut self) -> Result<DeviceState, DriverError>;
    /// Force to render on the tip (N, device frame) until the next write. Drivers saturate at
    /// `info().max_force` and refuse non-finite values. No allocation.
    fn write_force(&mut self, force: &Vector3<f64>) -> Result<(), DriverError>;
    /// Name and limits (may allocate).
    fn info(&self) -> DeviceInfo;
    /// Connection, error and force state. No allocation.
    fn status(&self) -> DeviceStatus;
    /// What the person holding the device sees of the payload this cycle. Hardware ignores
    /// it; the simulated device passes it to its virtual operator.
    fn show_payload(&mut self, _seen: &SeenPayload) {}
    /// The handle the watchdog cuts the force with (may allocate; called once, after `open`).
    /// None: the driver cannot, and a stuck call keeps the last force until it returns.
    fn force_cutoff(&self) -> Option<Arc<dyn ForceCutoff>> {
        None
    }
}

impl<D: HapticDriver + ?Sized> HapticDriver for Box<D> {
    fn open(&mut self) -> Result<(), OpenError> {
        (**self).open()
    }
    fn close(&mut self) -> Result<(), DriverError> {
        (**self).close()
    }
    fn read(&mut self) -> Result<DeviceState, DriverError> {
        (**self).read()
    }
    fn write_force(&mut self, force: &Vector3<f64>) -> Result<(), DriverError> {
        (**self).write_force(force)
    }
    fn info(&self) -> DeviceInfo {
        (**self).info()
    }
    fn status(&self) -> DeviceStatus {
        (**self).status()
    }
    fn show_payload(&mut self, seen: &SeenPayload) {
        (**self).show_payload(seen)
    }
    fn force_cutoff(&self) -> Option<Arc<dyn ForceCutoff>> {
        (**self).force_cutoff()
    }
}

/// Saturates `f` at `max` N keeping its direction; non-finite input gives zero.
pub fn saturate(f: &Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = f.norm();
    if !n.is_finite() {
        Vector3::zeros()
    } else if n > max {
        f * (max / n)
    } else {
        *f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn omni_info_is_valid_and_checked() {
        let i = DeviceInfo::phantom_omni_like("omni");
        assert!(i.validate().is_ok());
        let mut bad = i.clone();
        bad.actuated_axes = 4;
        assert_eq!(bad.validate().unwrap_err().field, "info.actuated_axes");
        let mut bad = i;
        bad.max_force = f64::NAN;
        let e = bad.validate().unwrap_err();
        assert_eq!(e.field, "info.max_force");
        assert!(e.to_string().contains("info.max_force"));
    }

    #[test]
    fn saturation_keeps_direction() {
        let f = saturate(&Vector3::new(3.0, 4.0, 0.0), 2.5);
        assert!((f.norm() - 2.5).abs() < 1e-12);
        assert!((f.x / f.y - 0.75).abs() < 1e-12);
        assert_eq!(saturate(&Vector3::new(0.1, 0.0, 0.0), 2.5).x, 0.1);
        assert_eq!(
            saturate(&Vector3::new(f64::INFINITY, 0.0, 0.0), 2.5),
            Vector3::zeros()
        );
    }
}
