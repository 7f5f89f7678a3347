//! A process of another build (another layout version in its type names) is refused when it
//! opens a service of this one, with a message that says so.

use acts_kit::{KitError, Mode, Session};
use acts_shm_types::{HapticCommand, LAYOUT_VERSION};
use iceoryx2::prelude::ZeroCopySend;

/// `HapticCommand` as an older revision declared it: the same shape under another version tag.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("acts::HapticCommand@v0")]
struct OldHapticCommand {
    velocity: [f64; 3],
    rpy_rate: [f64; 3],
    elevation_rate: f64,
    feedback_force: [f64; 3],
    feedback_force_world: [f64; 3],
    mode: u32,
    buttons: u32,
    device_ok: u32,
    _pad: u32,
    tank_injected_j: f64,
    tank_bound_j: f64,
}

#[test]
fn a_peer_of_another_layout_version_is_refused_at_connection() {
    assert_eq!(
        size_of::<OldHapticCommand>(),
        size_of::<HapticCommand>(),
        "the test needs the same shape, so only the version tag differs"
    );
    let id = format!("kit-layout-{}", std::process::id());
    let ours = Session::open(&id, "haptic", Mode::Realtime).unwrap();
    let _publisher = ours
        .publish::<HapticCommand>("acts/haptic_command", 1)
        .unwrap();

    let theirs = Session::open(&id, "generator", Mode::Realtime).unwrap();
    let e = match theirs.subscribe::<OldHapticCommand>("acts/haptic_command", 4) {
        Ok(_) => panic!("a subscriber of layout v0 connected to a v1 service"),
        Err(e) => e,
    };
    assert!(matches!(e, KitError::Layout { .. }), "{e:?}");
    let msg = e.to_string();
    let current = format!("acts::HapticCommand@v{LAYOUT_VERSION}");
    for part in [
        "acts/haptic_command",
        "another acts revision",
        "layout version mismatch",
        "rebuild all processes",
        &current,
        "acts::HapticCommand@v0",
    ] {
        assert!(msg.contains(part), "{part:?} not in: {msg}");
    }
    // A peer of this build connects.
    assert!(
        theirs
            .subscribe::<HapticCommand>("acts/haptic_command", 4)
            .is_ok()
    );
    drop((_publisher, ours, theirs));
    // What the launcher does after a session.
    acts_kit::ipc::remove_session_entries(&id);
}
