//! Example acts haptic plugin: the C ABI of `processes/haptic/include/acts_haptic_driver.h`
//! (version 1) implemented in Rust, around a simulated spring-centred 3-DoF device. It is what
//! a vendor wrapper (OpenHaptics, Force Dimension) looks like, and the fixture of acts-haptic's
//! plugin tests.
//!
//! Device: m q_ddot = F - k q - c q_dot per axis (device frame, SI), semi-implicit Euler, one
//! period `dt` per `read` (the plugin is sampled once per servo tick). F is the last written
//! force saturated at 3.3 N. At rest under a constant F the tip sits at F / k.
//!
//! `open` args (whitespace or comma separated `key=value`, all optional): `stiffness` (N/m,
//! 200), `damping` (N s/m, 2), `mass` (kg, 0.1), `dt` (s, 0.001), `offset_x` (m, initial tip x,
//! 0), and fault injection for tests: `nan_after=N` (reads after the N-th report NaN),
//! `disconnect_after=N` (reads after the N-th fail with ERR_DISCONNECTED),
//! `reconnect_after=M` (from the M-th read on, the device answers again), `freeze_after=N`
//! (reads after the N-th repeat its timestamp) and `block_after=N` with `block_ms=M` (read N+1
//! blocks M ms, 200 by default, like a stuck USB transfer).
//!
//! It also exports the optional `acts_haptic_force_off`: an atomic flag, kept outside the state
//! the per-cycle calls use, so the host's watchdog can set it while a read is blocked. While it
//! is set the spring feels no force and reads clear STATUS_FORCE_ENABLED.
//!
//! The types below mirror the header; the host checks sizes and offsets against it.

use std::cell::UnsafeCell;
use std::ffi::{CStr, c_char, c_void};
use std::sync::atomic::{AtomicBool, Ordering};

const ABI_VERSION: u32 = 1;
const NAME_LEN: usize = 64;
const OK: i32 = 0;
const ERR_NOT_OPEN: i32 = -1;
const ERR_DISCONNECTED: i32 = -2;
const ERR_INVALID: i32 = -3;
const STATUS_CONNECTED: u32 = 1 << 0;
const STATUS_FORCE_ENABLED: u32 = 1 << 1;
const MAX_FORCE: f64 = 3.3;
const HALF_EXTENTS: [f64; 3] = [0.08, 0.06, 0.035];
const NAME: &str = "acts example spring device";

/// `acts_haptic_state_t`.
#[repr(C)]
pub struct State {
    position: [f64; 3],
    velocity: [f64; 3],
    timestamp_ns: u64,
    buttons: u32,
    status: u32,
}

/// `acts_haptic_info_t`.
#[repr(C)]
pub struct Info {
    name: [c_char; NAME_LEN],
    actuated_axes: u32,
    reserved: u32,
    workspace_half_extents: [f64; 3],
    max_force: f64,
    max_stiffness: f64,
}

/// `acts_haptic_driver_t`.
#[repr(C)]
pub struct Driver {
    abi_version: u32,
    struct_size: u32,
    handle: *mut c_void,
    open: Option<unsafe extern "C" fn(*mut c_void, *const c_char) -> i32>,
    close: Option<unsafe extern "C" fn(*mut c_void) -> i32>,
    read: Option<unsafe extern "C" fn(*mut c_void, *mut State) -> i32>,
    write_force: Option<unsafe extern "C" fn(*mut c_void, *const f64) -> i32>,
    info: Option<unsafe extern "C" fn(*mut c_void, *mut Info) -> i32>,
    destroy: Option<unsafe extern "C" fn(*mut c_void)>,
}

/// Parameters from the `open` args.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params {
    stiffness: f64,
    damping: f64,
    mass: f64,
    dt: f64,
    offset_x: f64,
    nan_after: Option<u64>,
    disconnect_after: Option<u64>,
    reconnect_after: Option<u64>,
    freeze_after: Option<u64>,
    block_after: Option<u64>,
    block_ms: u64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            stiffness: 200.0,
            damping: 2.0,
            mass: 0.1,
            dt: 1e-3,
            offset_x: 0.0,
            nan_after: None,
            disconnect_after: None,
            reconnect_after: None,
            freeze_after: None,
            block_after: None,
            block_ms: 200,
        }
    }
}

/// Parses `key=value` pairs; None on an unknown key or a bad value.
fn parse_args(s: &str) -> Option<Params> {
    let mut p = Params::default();
    for kv in s
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
    {
        let (k, v) = kv.split_once('=')?;
        let pos = |v: &str| v.parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0);
        match k {
            "stiffness" => p.stiffness = pos(v)?,
            "damping" => p.damping = v.parse().ok().filter(|x: &f64| *x >= 0.0)?,
            "mass" => p.mass = pos(v)?,
            "dt" => p.dt = pos(v)?,
            "offset_x" => p.offset_x = v.parse().ok().filter(|x: &f64| x.is_finite())?,
            "nan_after" => p.nan_after = Some(v.parse().ok()?),
            "disconnect_after" => p.disconnect_after = Some(v.parse().ok()?),
            "reconnect_after" => p.reconnect_after = Some(v.parse().ok()?),
            "freeze_after" => p.freeze_after = Some(v.parse().ok()?),
            "block_after" => p.block_after = Some(v.parse().ok()?),
            "block_ms" => p.block_ms = v.parse().ok()?,
            _ => return None,
        }
    }
    Some(p)
}

/// The simulated device.
#[derive(Debug, Clone, Default)]
struct Spring {
    p: Params,
    q: [f64; 3],
    v: [f64; 3],
    f: [f64; 3],
    open: bool,
    reads: u64,
}

impl Spring {
    fn open(&mut self, p: Params) {
        *self = Self {
            p,
            q: [p.offset_x, 0.0, 0.0],
            open: true,
            ..Default::default()
        };
    }

    fn disconnected(&self) -> bool {
        let n = self.reads;
        self.p.disconnect_after.is_some_and(|d| n > d)
            && self.p.reconnect_after.is_none_or(|r| n < r)
    }

    /// One period of m q_ddot = F - k q - c q_dot; F is zero while `off` (the host's cutoff).
    fn read(&mut self, off: &AtomicBool) -> Result<State, i32> {
        if !self.open {
            return Err(ERR_NOT_OPEN);
        }
        self.reads += 1;
        if self.disconnected() {
            return Err(ERR_DISCONNECTED);
        }
        let p = self.p;
        if p.block_after.is_some_and(|n| self.reads == n + 1) {
            std::thread::sleep(std::time::Duration::from_millis(p.block_ms));
        }
        // After the block: a cut made meanwhile shows in this very sample.
        let off = off.load(Ordering::Acquire);
        let f = if off { [0.0; 3] } else { self.f };
        for i in 0..3 {
            let a = (f[i] - p.stiffness * self.q[i] - p.damping * self.v[i]) / p.mass;
            self.v[i] += a * p.dt;
            self.q[i] += self.v[i] * p.dt;
        }
        let stamped = p.freeze_after.map_or(self.reads, |n| self.reads.min(n));
        let mut s = State {
            position: self.q,
            velocity: self.v,
            timestamp_ns: (stamped as f64 * p.dt * 1e9).round() as u64,
            buttons: 0,
            status: if off {
                STATUS_CONNECTED
            } else {
                STATUS_CONNECTED | STATUS_FORCE_ENABLED
            },
        };
        if self.p.nan_after.is_some_and(|n| self.reads > n) {
            s.position = [f64::NAN; 3];
        }
        Ok(s)
    }

    fn write_force(&mut self, f: [f64; 3]) -> i32 {
        if !self.open {
            return ERR_NOT_OPEN;
        }
        if self.disconnected() {
            return ERR_DISCONNECTED;
        }
        if !f.iter().all(|x| x.is_finite()) {
            self.f = [0.0; 3];
            return ERR_INVALID;
        }
        let n = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let s = if n > MAX_FORCE { MAX_FORCE / n } else { 1.0 };
        self.f = f.map(|x| x * s);
        OK
    }
}

/// One instance: the table first, so a pointer to the instance is a pointer to the table.
#[repr(C)]
struct Instance {
    table: Driver,
    /// Set by `acts_haptic_force_off` from another thread: shared, never behind `&mut`.
    off: AtomicBool,
    /// Used by the table's functions, one thread at a time (the header's contract).
    dev: UnsafeCell<Spring>,
}

/// Recovers the instance from a handle.
///
/// # Safety
/// `h` is NULL or a handle returned by `acts_haptic_driver_v1` and not yet destroyed.
unsafe fn instance<'a>(h: *mut c_void) -> Option<&'a Instance> {
    // SAFETY: per the contract above, a non-NULL `h` points to a live Instance; only shared
    // references to it are made, mutation goes through the atomic or the UnsafeCell.
    unsafe { h.cast::<Instance>().as_ref() }
}

unsafe extern "C" fn open(h: *mut c_void, args: *const c_char) -> i32 {
    // SAFETY: the host passes the handle it got from the entry (header contract).
    let Some(i) = (unsafe { instance(h) }) else {
        return ERR_INVALID;
    };
    let params = if args.is_null() {
        Some(Params::default())
    } else {
        // SAFETY: a non-NULL `args` is NUL-terminated and valid for the call (header).
        let s = unsafe { CStr::from_ptr(args) };
        s.to_str().ok().and_then(parse_args)
    };
    match params {
        Some(p) => {
            // SAFETY: table functions run one thread at a time (header): the only reference.
            unsafe { &mut *i.dev.get() }.open(p);
            OK
        }
        None => ERR_INVALID,
    }
}

unsafe extern "C" fn close(h: *mut c_void) -> i32 {
    // SAFETY: handle from the entry (header contract).
    let Some(i) = (unsafe { instance(h) }) else {
        return ERR_INVALID;
    };
    // SAFETY: table functions run one thread at a time (header): the only reference.
    let d = unsafe { &mut *i.dev.get() };
    d.open = false;
    d.f = [0.0; 3];
    OK
}

unsafe extern "C" fn read(h: *mut c_void, out: *mut State) -> i32 {
    // SAFETY: handle from the entry (header contract).
    let Some(i) = (unsafe { instance(h) }) else {
        return ERR_INVALID;
    };
    if out.is_null() {
        return ERR_INVALID;
    }
    // SAFETY: table functions run one thread at a time (header): the only reference.
    match unsafe { &mut *i.dev.get() }.read(&i.off) {
        Ok(s) => {
            // SAFETY: a non-NULL `out` points to a writable acts_haptic_state_t (header).
            unsafe { out.write(s) };
            OK
        }
        Err(rc) => rc,
    }
}

unsafe extern "C" fn write_force(h: *mut c_void, f: *const f64) -> i32 {
    // SAFETY: handle from the entry (header contract).
    let Some(i) = (unsafe { instance(h) }) else {
        return ERR_INVALID;
    };
    if f.is_null() {
        return ERR_INVALID;
    }
    // SAFETY: a non-NULL `f` points to 3 readable doubles (header: `const double force[3]`).
    let f = unsafe { [f.read(), f.add(1).read(), f.add(2).read()] };
    // SAFETY: table functions run one thread at a time (header): the only reference.
    unsafe { &mut *i.dev.get() }.write_force(f)
}

unsafe extern "C" fn info(h: *mut c_void, out: *mut Info) -> i32 {
    if h.is_null() || out.is_null() {
        return ERR_INVALID;
    }
    let mut name = [0 as c_char; NAME_LEN];
    for (d, s) in name.iter_mut().zip(NAME.bytes().take(NAME_LEN - 1)) {
        *d = s as c_char;
    }
    let info = Info {
        name,
        actuated_axes: 3,
        reserved: 0,
        workspace_half_extents: HALF_EXTENTS,
        max_force: MAX_FORCE,
        max_stiffness: 1000.0,
    };
    // SAFETY: a non-NULL `out` points to a writable acts_haptic_info_t (header).
    unsafe { out.write(info) };
    OK
}

unsafe extern "C" fn destroy(h: *mut c_void) {
    if !h.is_null() {
        // SAFETY: `h` is the Box::into_raw pointer of the entry call, destroyed once (header).
        drop(unsafe { Box::from_raw(h.cast::<Instance>()) });
    }
}

/// The header's optional watchdog hook: forces off (`off` != 0) or back on. Any thread, any
/// time before `destroy`, concurrently with a blocked read: it only touches the atomic flag.
///
/// # Safety
/// `h` is NULL or a handle returned by `acts_haptic_driver_v1` and not yet destroyed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn acts_haptic_force_off(h: *mut c_void, off: i32) {
    // SAFETY: handle from the entry, not yet destroyed (header contract).
    if let Some(i) = unsafe { instance(h) } {
        i.off.store(off != 0, Ordering::Release);
    }
}

/// The entry point of the header: one new instance per call.
#[unsafe(no_mangle)]
pub extern "C" fn acts_haptic_driver_v1() -> *const Driver {
    let inst = Box::into_raw(Box::new(Instance {
        table: Driver {
            abi_version: ABI_VERSION,
            struct_size: std::mem::size_of::<Driver>() as u32,
            handle: std::ptr::null_mut(),
            open: Some(open),
            close: Some(close),
            read: Some(read),
            write_force: Some(write_force),
            info: Some(info),
            destroy: Some(destroy),
        },
        off: AtomicBool::new(false),
        dev: UnsafeCell::new(Spring::default()),
    }));
    // SAFETY: `inst` is a fresh, valid, unaliased allocation; we store its own address as the
    // handle. The table is the first field of a #[repr(C)] struct, so `inst` is its address.
    unsafe { (*inst).table.handle = inst.cast() };
    inst.cast::<Driver>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn args_parse_and_reject_unknown_keys() {
        let p = parse_args("stiffness=400, damping=1 nan_after=5").unwrap();
        assert_eq!((p.stiffness, p.damping, p.nan_after), (400.0, 1.0, Some(5)));
        assert_eq!(parse_args("").unwrap(), Params::default());
        assert!(parse_args("stiffnes=400").is_none());
        assert!(parse_args("mass=-1").is_none());
        assert!(parse_args("dt").is_none());
    }

    #[test]
    fn spring_settles_at_f_over_k() {
        let mut s = Spring::default();
        s.open(Params::default());
        assert_eq!(s.write_force([1.0, 0.0, -0.5]), OK);
        let on = AtomicBool::new(false);
        let mut st = s.read(&on).unwrap();
        for _ in 0..3000 {
            st = s.read(&on).unwrap();
        }
        // 1 N / 200 N/m = 5 mm, -0.5 N -> -2.5 mm.
        assert!((st.position[0] - 0.005).abs() < 1e-9);
        assert!((st.position[2] + 0.0025).abs() < 1e-9);
        assert_eq!(st.timestamp_ns, 3_001_000_000);
        // Saturation at 3.3 N.
        s.write_force([10.0, 0.0, 0.0]);
        assert!((s.f[0] - 3.3).abs() < 1e-12);
    }

    #[test]
    fn faults_follow_the_args() {
        let on = AtomicBool::new(false);
        let mut s = Spring::default();
        s.open(parse_args("disconnect_after=2 reconnect_after=4 nan_after=5").unwrap());
        assert!(s.read(&on).is_ok() && s.read(&on).is_ok());
        assert_eq!(s.read(&on).err(), Some(ERR_DISCONNECTED));
        assert_eq!(s.write_force([0.0; 3]), ERR_DISCONNECTED);
        assert!(s.read(&on).unwrap().position[0].is_finite()); // read 4: back
        assert!(s.read(&on).unwrap().position[0].is_finite()); // read 5
        assert!(s.read(&on).unwrap().position[0].is_nan()); // read 6
        s.open(parse_args("freeze_after=2").unwrap());
        let stamps: Vec<u64> = (0..4).map(|_| s.read(&on).unwrap().timestamp_ns).collect();
        assert_eq!(stamps, [1_000_000, 2_000_000, 2_000_000, 2_000_000]);
    }

    #[test]
    fn forces_off_are_not_felt_and_show_in_the_status() {
        let mut s = Spring::default();
        s.open(parse_args("block_after=1 block_ms=5").unwrap());
        s.write_force([1.0, 0.0, 0.0]);
        let off = AtomicBool::new(true);
        let t0 = std::time::Instant::now();
        s.read(&off).unwrap();
        let st = s.read(&off).unwrap(); // read 2 blocks 5 ms
        assert!(t0.elapsed() >= std::time::Duration::from_millis(5));
        assert_eq!((st.position, st.status), ([0.0; 3], STATUS_CONNECTED));
        off.store(false, Ordering::Release);
        let st = s.read(&off).unwrap();
        assert!(st.position[0] > 0.0);
        assert_eq!(st.status, STATUS_CONNECTED | STATUS_FORCE_ENABLED);
    }
}
