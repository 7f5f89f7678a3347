//! `PluginDriver`: a [`HapticDriver`] loaded at run time from a shared library that implements
//! the C ABI of `include/acts_haptic_driver.h` (version [`ABI_VERSION`]), so a vendor SDK
//! (OpenHaptics, Force Dimension) can be wrapped without rebuilding acts.
//!
//! The `#[repr(C)]` types below mirror the header field by field (device frame, SI units; see
//! the header for the contract). `unsafe` appears only where acts calls into the library, each
//! with the part of the header's contract it relies on.
//!
//! The optional export `acts_haptic_force_off` ([`FORCE_OFF_SYMBOL`]) is the plugin's
//! [`ForceCutoff`] for the watchdog; without it acts warns at `open` that the watchdog cannot cut
//! the force of a stuck call.

use crate::driver::{
    DeviceInfo, DeviceState, DeviceStatus, DriverError, ForceCutoff, ForceDisabledReason,
    HapticDriver, OpenError, saturate,
};
use libloading::Library;
use nalgebra::Vector3;
use std::ffi::{CString, c_char, c_void};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

/// `ACTS_HAPTIC_ABI_VERSION`.
pub const ABI_VERSION: u32 = 1;
/// `ACTS_HAPTIC_ENTRY_SYMBOL`.
pub const ENTRY_SYMBOL: &str = "acts_haptic_driver_v1";
/// `ACTS_HAPTIC_FORCE_OFF_SYMBOL`: the optional watchdog hook.
pub const FORCE_OFF_SYMBOL: &str = "acts_haptic_force_off";
/// `ACTS_HAPTIC_NAME_LEN`.
pub const NAME_LEN: usize = 64;

pub const OK: i32 = 0;
pub const ERR_NOT_OPEN: i32 = -1;
pub const ERR_DISCONNECTED: i32 = -2;
pub const ERR_INVALID: i32 = -3;

pub const STATUS_CONNECTED: u32 = 1 << 0;
pub const STATUS_FORCE_ENABLED: u32 = 1 << 1;
pub const STATUS_ERROR: u32 = 1 << 2;
pub const STATUS_SAFETY: u32 = 1 << 3;
pub const STATUS_OVERHEAT: u32 = 1 << 4;

/// `acts_haptic_state_t`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CState {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub timestamp_ns: u64,
    pub buttons: u32,
    pub status: u32,
}

/// `acts_haptic_info_t`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CInfo {
    pub name: [c_char; NAME_LEN],
    pub actuated_axes: u32,
    pub reserved: u32,
    pub workspace_half_extents: [f64; 3],
    pub max_force: f64,
    pub max_stiffness: f64,
}

impl Default for CInfo {
    fn default() -> Self {
        Self {
            name: [0; NAME_LEN],
            actuated_axes: 0,
            reserved: 0,
            workspace_half_extents: [0.0; 3],
            max_force: 0.0,
            max_stiffness: 0.0,
        }
    }
}

pub type OpenFn = unsafe extern "C" fn(*mut c_void, *const c_char) -> i32;
pub type CloseFn = unsafe extern "C" fn(*mut c_void) -> i32;
pub type ReadFn = unsafe extern "C" fn(*mut c_void, *mut CState) -> i32;
pub type WriteForceFn = unsafe extern "C" fn(*mut c_void, *const f64) -> i32;
pub type InfoFn = unsafe extern "C" fn(*mut c_void, *mut CInfo) -> i32;
pub type DestroyFn = unsafe extern "C" fn(*mut c_void);
/// Type of the entry symbol.
pub type EntryFn = unsafe extern "C" fn() -> *const CDriver;
/// Type of `acts_haptic_force_off(handle, off)`.
pub type ForceOffFn = unsafe extern "C" fn(*mut c_void, i32);

/// `acts_haptic_driver_t`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct CDriver {
    pub abi_version: u32,
    pub struct_size: u32,
    pub handle: *mut c_void,
    pub open: Option<OpenFn>,
    pub close: Option<CloseFn>,
    pub read: Option<ReadFn>,
    pub write_force: Option<WriteForceFn>,
    pub info: Option<InfoFn>,
    pub destroy: Option<DestroyFn>,
}

/// Why a plugin could not be loaded; every variant names the library path.
#[derive(Debug)]
pub enum LoadError {
    /// dlopen failed.
    Library { path: PathBuf, reason: String },
    /// The entry symbol is not exported.
    MissingSymbol { path: PathBuf, symbol: &'static str },
    /// The entry returned NULL (the plugin could not create an instance).
    NullDriver { path: PathBuf },
    AbiVersion {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    StructSize {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    /// A NULL function pointer in the table.
    MissingFunction {
        path: PathBuf,
        function: &'static str,
    },
    /// `info` failed or reported values out of range.
    Info { path: PathBuf, reason: String },
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Library { path, reason } => {
                write!(f, "haptic plugin {}: cannot load: {reason}", path.display())
            }
            Self::MissingSymbol { path, symbol } => write!(
                f,
                "haptic plugin {}: missing symbol `{symbol}`",
                path.display()
            ),
            Self::NullDriver { path } => write!(
                f,
                "haptic plugin {}: `{ENTRY_SYMBOL}` returned NULL",
                path.display()
            ),
            Self::AbiVersion {
                path,
                found,
                expected,
            } => write!(
                f,
                "haptic plugin {}: ABI version mismatch: plugin has {found}, acts expects {expected}",
                path.display()
            ),
            Self::StructSize {
                path,
                found,
                expected,
            } => write!(
                f,
                "haptic plugin {}: driver table of {found} bytes, acts expects at least {expected}",
                path.display()
            ),
            Self::MissingFunction { path, function } => write!(
                f,
                "haptic plugin {}: function `{function}` is NULL in the driver table",
                path.display()
            ),
            Self::Info { path, reason } => {
                write!(f, "haptic plugin {}: bad info: {reason}", path.display())
            }
        }
    }
}

impl std::error::Error for LoadError {}

/// The table with every function present.
#[derive(Debug, Clone, Copy)]
struct Table {
    handle: *mut c_void,
    open: OpenFn,
    close: CloseFn,
    read: ReadFn,
    write_force: WriteForceFn,
    info: InfoFn,
    destroy: DestroyFn,
}

/// `acts_haptic_force_off` bound to one instance, for the watchdog thread.
struct PluginCutoff {
    force_off: ForceOffFn,
    handle: *mut c_void,
    /// False once the instance is about to be destroyed. Held during each call, so the drop
    /// waits for a call in flight and none comes after.
    alive: Mutex<bool>,
}

// SAFETY: the header allows `acts_haptic_force_off` from any thread, concurrently with the
// instance's other calls; the handle is passed to nothing else here, and only while `alive`.
unsafe impl Send for PluginCutoff {}
// SAFETY: as for Send; concurrent calls are serialised by `alive` anyway.
unsafe impl Sync for PluginCutoff {}

impl PluginCutoff {
    fn call(&self, off: i32) {
        let alive = self.alive.lock().unwrap_or_else(PoisonError::into_inner);
        if *alive {
            // SAFETY: the instance is not destroyed (checked under the lock `release` takes);
            // the header makes this call safe from any thread.
            unsafe { (self.force_off)(self.handle, off) };
        }
    }

    /// No call after this returns.
    fn release(&self) {
        *self.alive.lock().unwrap_or_else(PoisonError::into_inner) = false;
    }
}

impl ForceCutoff for PluginCutoff {
    fn cut(&self) {
        self.call(1);
    }
    fn restore(&self) {
        self.call(0);
    }
}

/// A device driver in a shared library. Not `Send`: the header allows one thread at a time,
/// and the haptic loop owns it (only its force cutoff is shared with the watchdog thread).
pub struct PluginDriver {
    table: Table,
    cutoff: Option<Arc<PluginCutoff>>,
    path: PathBuf,
    args: Option<CString>,
    info: DeviceInfo,
    open: bool,
    flags: u32,
    last_error: Option<DriverError>,
    /// Dropped after `destroy` (see `Drop`): the code must outlive the instance.
    _lib: Library,
}

impl fmt::Debug for PluginDriver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PluginDriver")
            .field("path", &self.path)
            .field("info", &self.info)
            .field("open", &self.open)
            .field("force_off", &self.cutoff.is_some())
            .finish()
    }
}

fn code_error(rc: i32) -> DriverError {
    match rc {
        ERR_NOT_OPEN => DriverError::NotOpen,
        ERR_DISCONNECTED => DriverError::Disconnected,
        ERR_INVALID => DriverError::InvalidArgument,
        c => DriverError::Device(c),
    }
}

fn info_from_c(c: &CInfo) -> DeviceInfo {
    let bytes: Vec<u8> = c
        .name
        .iter()
        .take_while(|&&b| b != 0)
        .map(|&b| b as u8)
        .collect();
    DeviceInfo {
        name: String::from_utf8_lossy(&bytes).into_owned(),
        actuated_axes: c.actuated_axes,
        workspace_half_extents: Vector3::from(c.workspace_half_extents),
        max_force: c.max_force,
        max_stiffness: c.max_stiffness,
    }
}

impl PluginDriver {
    /// Loads the library at `path` and creates one device instance (not opened yet).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LoadError> {
        Self::load_with_args(path, None)
    }

    /// As [`Self::load`], with the configuration string passed to the plugin's `open`.
    pub fn load_with_args(path: impl AsRef<Path>, args: Option<&str>) -> Result<Self, LoadError> {
        let path = path.as_ref().to_path_buf();
        let args = match args {
            Some(a) => Some(CString::new(a).map_err(|_| LoadError::Info {
                path: path.clone(),
                reason: "open args contain a NUL byte".into(),
            })?),
            None => None,
        };
        // SAFETY: loading runs the library's initialisers; a haptic plugin is trusted code
        // chosen by the operator's config, like any driver.
        let lib = unsafe { Library::new(&path) }.map_err(|e| LoadError::Library {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        // SAFETY: the header declares the entry as `const acts_haptic_driver_t *(void)`,
        // which is `EntryFn`.
        let entry: EntryFn = match unsafe { lib.get::<EntryFn>(ENTRY_SYMBOL) } {
            Ok(s) => *s,
            Err(_) => {
                return Err(LoadError::MissingSymbol {
                    path,
                    symbol: ENTRY_SYMBOL,
                });
            }
        };
        // SAFETY: `entry` has the declared signature and no preconditions.
        let ptr = unsafe { entry() };
        if ptr.is_null() {
            return Err(LoadError::NullDriver { path });
        }
        // SAFETY: the header puts `abi_version` and `struct_size` first in every ABI version,
        // so reading them is valid before the version is known.
        let (found, size) = unsafe { ((*ptr).abi_version, (*ptr).struct_size) };
        if found != ABI_VERSION {
            // The layout is unknown: the instance is leaked rather than destroyed blindly.
            return Err(LoadError::AbiVersion {
                path,
                found,
                expected: ABI_VERSION,
            });
        }
        let expected = std::mem::size_of::<CDriver>() as u32;
        if size < expected {
            // `destroy` may lie beyond the plugin's table: leaked, as above.
            return Err(LoadError::StructSize {
                path,
                found: size,
                expected,
            });
        }
        // SAFETY: version 1 and at least sizeof(acts_haptic_driver_t) bytes: a valid v1 table,
        // which the plugin keeps alive until `destroy`; we copy it.
        let t: CDriver = unsafe { std::ptr::read(ptr) };
        let missing = |function| LoadError::MissingFunction {
            path: path.clone(),
            function,
        };
        let Some(destroy) = t.destroy else {
            return Err(missing("destroy"));
        };
        let release = |e: LoadError| {
            // SAFETY: the handle came from this table's entry call and is released once.
            unsafe { destroy(t.handle) };
            e
        };
        let table = Table {
            handle: t.handle,
            open: t.open.ok_or_else(|| release(missing("open")))?,
            close: t.close.ok_or_else(|| release(missing("close")))?,
            read: t.read.ok_or_else(|| release(missing("read")))?,
            write_force: t
                .write_force
                .ok_or_else(|| release(missing("write_force")))?,
            info: t.info.ok_or_else(|| release(missing("info")))?,
            destroy,
        };
        let mut c = CInfo::default();
        // SAFETY: valid handle; `c` is a writable acts_haptic_info_t.
        let rc = unsafe { (table.info)(table.handle, &mut c) };
        let info = info_from_c(&c);
        let bad_info = match (rc, info.validate()) {
            (OK, Ok(())) => None,
            (OK, Err(e)) => Some(e.to_string()),
            (rc, _) => Some(format!("info returned {rc}")),
        };
        if let Some(reason) = bad_info {
            return Err(release(LoadError::Info { path, reason }));
        }
        // SAFETY: the header declares the optional export as
        // `void acts_haptic_force_off(void *, int32_t)`, which is `ForceOffFn`.
        let force_off = unsafe { lib.get::<ForceOffFn>(FORCE_OFF_SYMBOL) }
            .ok()
            .map(|s| *s);
        let cutoff = force_off.map(|force_off| {
            Arc::new(PluginCutoff {
                force_off,
                handle: table.handle,
                alive: Mutex::new(true),
            })
        });
        Ok(Self {
            table,
            cutoff,
            path,
            args,
            info,
            open: false,
            flags: 0,
            last_error: None,
            _lib: lib,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Last status flags the plugin reported (`STATUS_*`).
    pub fn raw_status(&self) -> u32 {
        self.flags
    }

    fn check(&mut self, rc: i32) -> Result<(), DriverError> {
        if rc == OK {
            Ok(())
        } else {
            let e = code_error(rc);
            self.last_error = Some(e);
            if e == DriverError::Disconnected {
                self.flags &= !STATUS_CONNECTED;
            }
            Err(e)
        }
    }
}

impl HapticDriver for PluginDriver {
    fn open(&mut self) -> Result<(), OpenError> {
        let args = self.args.as_ref().map_or(std::ptr::null(), |a| a.as_ptr());
        // SAFETY: valid handle; `args` is NULL or a NUL-terminated string that outlives the call.
        let rc = unsafe { (self.table.open)(self.table.handle, args) };
        if rc != OK {
            return Err(OpenError {
                code: Some(rc),
                message: format!(
                    "haptic plugin {}: open failed: {}",
                    self.path.display(),
                    code_error(rc)
                ),
            });
        }
        self.open = true;
        self.flags = STATUS_CONNECTED | STATUS_FORCE_ENABLED;
        self.last_error = None;
        if self.cutoff.is_none() {
            tracing::warn!(
                "haptic plugin {}: no `{FORCE_OFF_SYMBOL}` export: the watchdog cannot cut its \
                 force while a call is stuck",
                self.path.display()
            );
        }
        Ok(())
    }

    fn close(&mut self) -> Result<(), DriverError> {
        if !self.open {
            return Ok(());
        }
        self.open = false;
        self.flags = 0;
        // SAFETY: valid handle of an open instance.
        let rc = unsafe { (self.table.close)(self.table.handle) };
        self.check(rc)
    }

    fn read(&mut self) -> Result<DeviceState, DriverError> {
        if !self.open {
            return Err(DriverError::NotOpen);
        }
        let mut c = CState::default();
        // SAFETY: valid handle; `c` is a writable acts_haptic_state_t.
        let rc = unsafe { (self.table.read)(self.table.handle, &mut c) };
        self.check(rc)?;
        self.flags = c.status;
        if c.status & STATUS_ERROR == 0 {
            self.last_error = None;
        }
        Ok(DeviceState {
            position: Vector3::from(c.position),
            velocity: Vector3::from(c.velocity),
            buttons: c.buttons,
            timestamp_ns: c.timestamp_ns,
        })
    }

    fn write_force(&mut self, force: &Vector3<f64>) -> Result<(), DriverError> {
        if !self.open {
            return Err(DriverError::NotOpen);
        }
        let finite = force.iter().all(|x| x.is_finite());
        let f: [f64; 3] = if finite {
            saturate(force, self.info.max_force).into()
        } else {
            [0.0; 3]
        };
        // SAFETY: valid handle; `f` is 3 readable doubles for the duration of the call.
        let rc = unsafe { (self.table.write_force)(self.table.handle, f.as_ptr()) };
        self.check(rc)?;
        if finite {
            Ok(())
        } else {
            Err(DriverError::InvalidArgument)
        }
    }

    fn info(&self) -> DeviceInfo {
        self.info.clone()
    }

    fn force_cutoff(&self) -> Option<Arc<dyn ForceCutoff>> {
        self.cutoff.clone().map(|c| c as Arc<dyn ForceCutoff>)
    }

    fn status(&self) -> DeviceStatus {
        if !self.open {
            return DeviceStatus::CLOSED;
        }
        let connected = self.flags & STATUS_CONNECTED != 0;
        let force_enabled = connected && self.flags & STATUS_FORCE_ENABLED != 0;
        let reason = if force_enabled {
            None
        } else if !connected {
            Some(ForceDisabledReason::Disconnected)
        } else if self.flags & STATUS_OVERHEAT != 0 {
            Some(ForceDisabledReason::Overheat)
        } else if self.flags & STATUS_SAFETY != 0 {
            Some(ForceDisabledReason::DeviceSafety)
        } else {
            Some(ForceDisabledReason::Error)
        };
        let error = if self.flags & STATUS_ERROR != 0 {
            Some(self.last_error.unwrap_or(DriverError::Device(0)))
        } else {
            self.last_error
        };
        DeviceStatus {
            connected,
            error,
            force_enabled,
            force_disabled_reason: reason,
        }
    }
}

impl Drop for PluginDriver {
    fn drop(&mut self) {
        // A cutoff handle may outlive the driver: it must not reach a destroyed instance.
        if let Some(c) = &self.cutoff {
            c.release();
        }
        let _ = self.close();
        // SAFETY: the handle came from the entry call and is destroyed exactly once, before
        // the library (a later field) is unloaded.
        unsafe { (self.table.destroy)(self.table.handle) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn layouts_match_the_header() {
        // Sizes and offsets the header documents (LP64).
        assert_eq!(size_of::<CState>(), 64);
        assert_eq!(offset_of!(CState, timestamp_ns), 48);
        assert_eq!(offset_of!(CState, buttons), 56);
        assert_eq!(offset_of!(CState, status), 60);
        assert_eq!(size_of::<CInfo>(), 112);
        assert_eq!(offset_of!(CInfo, actuated_axes), 64);
        assert_eq!(offset_of!(CInfo, workspace_half_extents), 72);
        assert_eq!(offset_of!(CInfo, max_stiffness), 104);
        assert_eq!(size_of::<CDriver>(), 64);
        assert_eq!(offset_of!(CDriver, handle), 8);
        assert_eq!(offset_of!(CDriver, destroy), 56);
        // Option<fn> is a nullable pointer.
        assert_eq!(size_of::<Option<OpenFn>>(), size_of::<*const c_void>());
    }

    #[test]
    fn missing_library_names_the_path() {
        let e = PluginDriver::load("/nonexistent/libnope.so").unwrap_err();
        assert!(matches!(e, LoadError::Library { .. }));
        assert!(e.to_string().contains("/nonexistent/libnope.so"));
    }

    #[test]
    fn return_codes_map_to_errors() {
        assert_eq!(code_error(ERR_NOT_OPEN), DriverError::NotOpen);
        assert_eq!(code_error(ERR_DISCONNECTED), DriverError::Disconnected);
        assert_eq!(code_error(ERR_INVALID), DriverError::InvalidArgument);
        assert_eq!(code_error(-1042), DriverError::Device(-1042));
    }
}
