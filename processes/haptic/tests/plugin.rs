//! Plugin drivers through the C ABI of include/acts_haptic_driver.h: the Rust example plugin
//! (built here if missing or older than its source) and small C plugins compiled from the
//! header itself, so the header, the Rust mirror types and the loader are checked together.

use acts_haptic::driver::{DeviceStatus, DriverError, HapticDriver};
use acts_haptic::feedback::FeedbackParams;
use acts_haptic::mapping::MappingParams;
use acts_haptic::plugin::{LoadError, PluginDriver, STATUS_FORCE_ENABLED};
use acts_haptic::safety::{Fault, HapticLoop, SafetyParams};
use acts_haptic::watchdog::WatchdogParams;
use acts_shm_types::SystemState;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The example plugin's .so, built once per test run when missing or stale.
fn example_plugin() -> &'static Path {
    static SO: OnceLock<PathBuf> = OnceLock::new();
    SO.get_or_init(|| {
        // Where cargo builds: CARGO_TARGET_DIR when set (relative to the workspace), else
        // the workspace's target/.
        let target = std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .map_or_else(|| root().join("target"), |t| root().join(t));
        let so = target.join("release/libacts_haptic_example_plugin.so");
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("example-plugin/src/lib.rs");
        let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        let stale = match (modified(&so), modified(&src)) {
            (Some(a), Some(b)) => a < b,
            _ => true,
        };
        if stale {
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let status = Command::new(cargo)
                .args(["build", "--release", "-p", "acts-haptic-example-plugin"])
                .current_dir(root())
                .status()
                .expect("run cargo build");
            assert!(status.success(), "building the example plugin failed");
        }
        assert!(so.exists(), "{} missing after the build", so.display());
        so
    })
}

fn opened(args: &str) -> PluginDriver {
    let mut d = PluginDriver::load_with_args(example_plugin(), Some(args)).unwrap();
    d.open().unwrap();
    d
}

#[test]
fn reads_and_writes_through_the_c_abi() {
    let mut d = opened("stiffness=200 damping=2");
    let info = d.info();
    assert_eq!(info.name, "acts example spring device");
    assert_eq!(info.actuated_axes, 3);
    assert_eq!(info.max_force, 3.3);
    assert_eq!(info.workspace_half_extents, Vector3::new(0.08, 0.06, 0.035));
    assert_eq!(d.status(), DeviceStatus::OK);
    // A constant 1 N along x: the spring holds the tip at F / k = 1 / 200 = 5 mm.
    d.write_force(&Vector3::new(1.0, 0.0, 0.0)).unwrap();
    let mut s = d.read().unwrap();
    for _ in 0..2999 {
        s = d.read().unwrap();
    }
    assert!((s.position.x - 0.005).abs() < 1e-9, "{}", s.position);
    assert!(s.velocity.norm() < 1e-9);
    assert_eq!(s.timestamp_ns, 3_000_000_000);
    // The host saturates at the device's 3.3 N: 10 N settles at 3.3 / 200 = 16.5 mm.
    d.write_force(&Vector3::new(10.0, 0.0, 0.0)).unwrap();
    for _ in 0..3000 {
        s = d.read().unwrap();
    }
    assert!((s.position.x - 0.0165).abs() < 1e-9);
    assert_eq!(
        d.write_force(&Vector3::new(f64::NAN, 0.0, 0.0)),
        Err(DriverError::InvalidArgument)
    );
    d.close().unwrap();
    assert_eq!(d.read(), Err(DriverError::NotOpen));
    // Reopen (a reconnect) starts a fresh device at the centre.
    d.open().unwrap();
    assert!(d.read().unwrap().position.norm() < 1e-12);
}

#[test]
fn released_tip_oscillates_at_sqrt_k_over_m() {
    // Undamped, 1 cm off centre: x = 0.01 cos(w t), w = sqrt(200 / 0.1) = 44.7 rad/s; the
    // first zero crossing is at pi / (2 w) = 35.1 ms.
    let mut d = opened("damping=0 offset_x=0.01");
    let mut k = 0;
    while d.read().unwrap().position.x > 0.0 {
        k += 1;
    }
    assert!((34..=36).contains(&k), "crossed zero after {k} ms");
}

fn still_payload() -> SystemState {
    SystemState {
        payload_orientation: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    }
}

#[test]
fn plugin_nan_is_caught_by_safety() {
    let d = opened("nan_after=700 offset_x=0.03");
    let mut l = HapticLoop::new(
        d,
        MappingParams::default(),
        FeedbackParams::default(),
        SafetyParams::default(),
    )
    .unwrap();
    let plant = still_payload();
    let mut moving = false;
    for _ in 0..700 {
        let out = l.cycle(Some(&plant), Some(0.001));
        assert_eq!(out.fault, None);
        assert_eq!(out.command.device_ok, 1);
        moving |= out.command.velocity[0] != 0.0;
    }
    // The released tip swung through +x: the command followed it.
    assert!(moving);
    for _ in 0..10 {
        let out = l.cycle(Some(&plant), Some(0.001));
        assert_eq!(out.fault, Some(Fault::NonFinite));
        assert_eq!(out.command.velocity, [0.0; 3]);
        assert_eq!(out.command.rpy_rate, [0.0; 3]);
        assert_eq!(out.command.elevation_rate, 0.0);
        assert_eq!(out.command.device_ok, 0);
        assert_eq!(out.force, Vector3::zeros());
    }
    assert_eq!(l.safety().counts().non_finite, 10);
}

#[test]
fn plugin_disconnect_gives_zero_command_then_resumes() {
    let d = opened("disconnect_after=100 reconnect_after=200");
    let mut l = HapticLoop::new(
        d,
        MappingParams::default(),
        FeedbackParams::default(),
        SafetyParams::default(),
    )
    .unwrap();
    let plant = still_payload();
    let faults: Vec<_> = (0..300)
        .map(|_| l.cycle(Some(&plant), Some(0.001)).fault)
        .collect();
    assert!(faults[..100].iter().all(|f| f.is_none()));
    assert!(
        faults[100..199]
            .iter()
            .all(|f| *f == Some(Fault::Disconnected))
    );
    assert!(faults[199..].iter().all(|f| f.is_none()));
    assert_eq!(l.safety().counts().disconnected, 99);
    assert_eq!(l.safety().counts().recoveries, 1);
}

fn looped(d: PluginDriver) -> HapticLoop<PluginDriver> {
    HapticLoop::new(
        d,
        MappingParams::default(),
        FeedbackParams::default(),
        SafetyParams::default(),
    )
    .unwrap()
}

#[test]
fn plugin_frozen_clock_is_refused() {
    let mut l = looped(opened("freeze_after=100"));
    let plant = still_payload();
    let faults: Vec<_> = (0..110)
        .map(|_| l.cycle(Some(&plant), Some(0.001)).fault)
        .collect();
    // Reads 101-103 repeat the stamp for 3 ms (tolerated); from read 104 on it is frozen.
    assert!(faults[..103].iter().all(Option::is_none), "{faults:?}");
    assert!(faults[103..].iter().all(|f| *f == Some(Fault::Frozen)));
    assert_eq!(l.safety().counts().frozen, 7);
}

#[test]
fn the_watchdog_cuts_a_blocked_plugin_read_through_the_c_abi() {
    // Read 51 blocks 200 ms; the example plugin reports the cut in that very sample.
    let mut l = looped(opened("block_after=50 block_ms=200"));
    assert!(l.start_watchdog(WatchdogParams::default()).unwrap());
    let plant = still_payload();
    for _ in 0..50 {
        l.cycle(Some(&plant), Some(0.001));
    }
    let out = l.cycle(Some(&plant), Some(0.001));
    assert_eq!(out.fault, Some(Fault::Watchdog));
    assert_eq!(out.force, Vector3::zeros());
    assert_eq!(l.driver().raw_status() & STATUS_FORCE_ENABLED, 0);
    let stats = l.stop_watchdog().unwrap();
    assert!(stats.can_cut && stats.trips >= 1, "{stats:?}");
    // Restored once zero was written: the next sample has forces on again.
    let out = l.cycle(Some(&plant), Some(0.001));
    assert_eq!(out.fault, None);
    assert_ne!(l.driver().raw_status() & STATUS_FORCE_ENABLED, 0);
}

/// A plugin written in C against the header: read reports fixed values and echoes the last
/// force as velocity, so every field crosses the boundary.
const C_PLUGIN: &str = r#"
#include "acts_haptic_driver.h"
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
/* The layout the Rust mirror types assume (see acts_haptic::plugin). */
_Static_assert(sizeof(acts_haptic_state_t) == 64, "state size");
_Static_assert(offsetof(acts_haptic_state_t, timestamp_ns) == 48, "state.timestamp_ns");
_Static_assert(offsetof(acts_haptic_state_t, status) == 60, "state.status");
_Static_assert(sizeof(acts_haptic_info_t) == 112, "info size");
_Static_assert(offsetof(acts_haptic_info_t, workspace_half_extents) == 72, "info.extents");
_Static_assert(offsetof(acts_haptic_info_t, max_stiffness) == 104, "info.max_stiffness");
_Static_assert(sizeof(acts_haptic_driver_t) == 64, "driver size");
_Static_assert(offsetof(acts_haptic_driver_t, handle) == 8, "driver.handle");
_Static_assert(offsetof(acts_haptic_driver_t, destroy) == 56, "driver.destroy");
#ifndef ABI
#define ABI ACTS_HAPTIC_ABI_VERSION
#endif
typedef struct { acts_haptic_driver_t table; int open; double f[3]; volatile int off; } inst_t;
static int32_t c_open(void *h, const char *args) { (void)args; ((inst_t *)h)->open = 1; return ACTS_HAPTIC_OK; }
static int32_t c_close(void *h) { ((inst_t *)h)->open = 0; return ACTS_HAPTIC_OK; }
static int32_t c_read(void *h, acts_haptic_state_t *s) {
    inst_t *i = h;
    if (!i->open) return ACTS_HAPTIC_ERR_NOT_OPEN;
    s->position[0] = 0.01; s->position[1] = -0.02; s->position[2] = 0.03;
    memcpy(s->velocity, i->f, sizeof i->f);
    if (i->off) memset(s->velocity, 0, sizeof s->velocity);
    s->timestamp_ns = 123456789u;
    s->buttons = ACTS_HAPTIC_BUTTON_1 | ACTS_HAPTIC_BUTTON_3;
    s->status = ACTS_HAPTIC_STATUS_CONNECTED | ACTS_HAPTIC_STATUS_SAFETY;
    return ACTS_HAPTIC_OK;
}
static int32_t c_write(void *h, const double f[3]) { memcpy(((inst_t *)h)->f, f, 3 * sizeof(double)); return ACTS_HAPTIC_OK; }
static int32_t c_info(void *h, acts_haptic_info_t *info) {
    (void)h;
    memset(info, 0, sizeof *info);
    strncpy(info->name, "c test device", ACTS_HAPTIC_NAME_LEN - 1);
    info->actuated_axes = 6;
    info->workspace_half_extents[0] = 0.1; info->workspace_half_extents[1] = 0.1; info->workspace_half_extents[2] = 0.05;
    info->max_force = 12.0; info->max_stiffness = 5000.0;
    return ACTS_HAPTIC_OK;
}
static void c_destroy(void *h) { free(h); }
#ifdef FORCE_OFF
/* Counts the calls, so the host can see none comes after destroy. */
int force_off_calls = 0;
void acts_haptic_force_off(void *h, int32_t off) { ((inst_t *)h)->off = off; force_off_calls++; }
#endif
#ifndef NO_ENTRY
const acts_haptic_driver_t *acts_haptic_driver_v1(void) {
    inst_t *i = calloc(1, sizeof *i);
    if (!i) return NULL;
    i->table.abi_version = ABI;
    i->table.struct_size = sizeof(acts_haptic_driver_t);
    i->table.handle = i;
    i->table.open = c_open; i->table.close = c_close; i->table.read = c_read;
#ifndef NULL_WRITE
    i->table.write_force = c_write;
#endif
    i->table.info = c_info; i->table.destroy = c_destroy;
    return &i->table;
}
#endif
"#;

/// Compiles C_PLUGIN with `defines` into a shared library.
fn c_plugin(name: &str, defines: &[&str]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("acts-haptic-c-plugins");
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join(format!("{name}.c"));
    std::fs::write(&src, C_PLUGIN).unwrap();
    let so = dir.join(format!("lib{name}.so"));
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("include");
    let out = Command::new("cc")
        .args([
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-Wno-unused-function",
            "-shared",
            "-fPIC",
            "-o",
        ])
        .arg(&so)
        .arg("-I")
        .arg(&include)
        .args(defines)
        .arg(&src)
        .output()
        .expect("run cc");
    assert!(
        out.status.success(),
        "cc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    so
}

#[test]
fn a_c_plugin_built_from_the_header_works() {
    let so = c_plugin("good", &[]);
    let mut d = PluginDriver::load(&so).unwrap();
    let info = d.info();
    assert_eq!(info.name, "c test device");
    assert_eq!(info.actuated_axes, 6);
    assert_eq!(info.workspace_half_extents, Vector3::new(0.1, 0.1, 0.05));
    assert_eq!((info.max_force, info.max_stiffness), (12.0, 5000.0));
    assert_eq!(d.read(), Err(DriverError::NotOpen));
    d.open().unwrap();
    d.write_force(&Vector3::new(1.0, -2.0, 0.5)).unwrap();
    let s = d.read().unwrap();
    assert_eq!(s.position, Vector3::new(0.01, -0.02, 0.03));
    assert_eq!(s.velocity, Vector3::new(1.0, -2.0, 0.5));
    assert_eq!((s.timestamp_ns, s.buttons), (123_456_789, 0b101));
    // Connected, but the device's own safety cut forces.
    let st = d.status();
    assert!(st.connected && !st.force_enabled);
    assert_eq!(
        st.force_disabled_reason,
        Some(acts_haptic::driver::ForceDisabledReason::DeviceSafety)
    );
}

#[test]
fn a_c_plugin_exporting_force_off_gives_the_watchdog_a_cutoff() {
    let so = c_plugin("forceoff", &["-DFORCE_OFF"]);
    // SAFETY: our own test library; its initialisers do nothing. Kept loaded to read the
    // counter after the driver is gone.
    let lib = unsafe { libloading::Library::new(&so) }.unwrap();
    // SAFETY: `force_off_calls` is an `int` in C_PLUGIN.
    let calls = unsafe { lib.get::<*const i32>("force_off_calls") }
        .map(|s| *s)
        .unwrap();
    // SAFETY: a valid static of the loaded library; the host writes it from one thread here.
    let count = || unsafe { calls.read_volatile() };
    let mut d = PluginDriver::load(&so).unwrap();
    d.open().unwrap();
    d.write_force(&Vector3::new(1.0, -2.0, 0.5)).unwrap();
    let cutoff = d.force_cutoff().expect("exported");
    // From another thread, as the watchdog does.
    let c = cutoff.clone();
    std::thread::spawn(move || c.cut()).join().unwrap();
    assert_eq!(d.read().unwrap().velocity, Vector3::zeros());
    cutoff.restore();
    assert_eq!(d.read().unwrap().velocity, Vector3::new(1.0, -2.0, 0.5));
    assert_eq!(count(), 2);
    // The handle outlives the driver, but never reaches the destroyed instance.
    drop(d);
    cutoff.cut();
    assert_eq!(count(), 2);
    // Without the export there is no cutoff (its own name: tests build in parallel).
    let d = PluginDriver::load(c_plugin("noforceoff", &[])).unwrap();
    assert!(d.force_cutoff().is_none());
}

#[test]
fn load_errors_name_the_path_and_the_cause() {
    let so = c_plugin("abi2", &["-DABI=2u"]);
    let e = PluginDriver::load(&so).unwrap_err();
    assert!(
        matches!(
            e,
            LoadError::AbiVersion {
                found: 2,
                expected: 1,
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(msg.contains(so.to_str().unwrap()) && msg.contains("ABI version mismatch"));

    let so = c_plugin("noentry", &["-DNO_ENTRY"]);
    let e = PluginDriver::load(&so).unwrap_err();
    assert!(matches!(e, LoadError::MissingSymbol { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains(so.to_str().unwrap()) && msg.contains("acts_haptic_driver_v1"));

    let so = c_plugin("nullwrite", &["-DNULL_WRITE"]);
    let e = PluginDriver::load(&so).unwrap_err();
    assert!(
        matches!(
            e,
            LoadError::MissingFunction {
                function: "write_force",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains(so.to_str().unwrap()));
}
