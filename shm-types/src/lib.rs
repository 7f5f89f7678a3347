//! Samples that cross process boundaries in acts.
//!
//! Conventions (shared by every process):
//! - SI units, `f64`, world frame z up (gravity along -z).
//! - Quaternions are `[w, x, y, z]`, unit norm, rotating body to world.
//! - Payload angular velocity is in the world frame; UAV angular velocity is in the UAV body frame
//!   (as in Eqs. 16 and 24 of the paper).
//! - Every array sized [`MAX_UAVS`] holds `count` valid entries; the rest are zero.
//! - Every sample travels with a [`Header`] as iceoryx2 user header: sequence number, tick,
//!   publish time and the stamps of the inputs it was computed from, so that the age of every
//!   input and the latency of the whole chain can be measured.
//!
//! All types are `#[repr(C)]` and `ZeroCopySend`: they live in shared memory as they are. The
//! ones that cross machines (command, state, statistics) are also `bytemuck::Pod` (no padding,
//! checked at compile time), so the bridge sends their bytes as they are.
//!
//! Layout version: every type's iceoryx2 type name is `acts::<Type>@v<LAYOUT_VERSION>`.
//! iceoryx2 compares the payload's and the user header's type name, size and alignment when a
//! port opens a service, so a process built from a revision with another layout is refused at
//! connection. A unit test pins a fingerprint of every layout (sizes, alignments, field offsets
//! and types): changing a layout fails it until [`LAYOUT_VERSION`], the type names and the
//! fingerprint are bumped together.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

pub mod inject;
pub mod topology;
mod validate;

pub use inject::{Inject, Injection};
pub use validate::{Invalid, MAX_MAGNITUDE, Reason, Validate};

/// Version of the sample layouts; part of every type name (`acts::PlantState@v5`). Bump it,
/// every `#[type_name]` and the pinned fingerprint (the `layout` test says so) whenever a
/// sample's layout changes.
pub const LAYOUT_VERSION: u32 = 5;

/// The iceoryx2 type name of `T` (for acts samples `acts::<Type>@v<LAYOUT_VERSION>`): what a
/// service records and compares when a port opens it.
pub fn type_name_of<T: ZeroCopySend>() -> &'static str {
    // SAFETY: reading the name is harmless; the trait's contract (the same name means the same
    // layout) is what the layout test and LAYOUT_VERSION keep.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// Capacity of every per-UAV array.
pub const MAX_UAVS: usize = 16;
/// Obstacles (the config's first ones) whose clearance the plant reports one by one.
pub const MAX_OBSTACLE_CLEARANCES: usize = 32;
/// Capacity of [`Header::inputs`].
pub const MAX_INPUTS: usize = 4;

/// Stamp of one input sample a sample was computed from.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::InputStamp@v5")]
pub struct InputStamp {
    pub seq: u64,
    pub tick: u64,
    /// CLOCK_MONOTONIC ns at which the input was published; 0 when the slot is unused.
    pub publish_ns: u64,
}

/// Header of every sample (iceoryx2 user header).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::Header@v5")]
pub struct Header {
    /// Per-publisher sequence number, starting at 0.
    pub seq: u64,
    /// Plant tick this sample belongs to (virtual time = tick * dt).
    pub tick: u64,
    /// CLOCK_MONOTONIC ns at publish.
    pub publish_ns: u64,
    /// Stamp of the oldest operator command this sample's data descends from (0: none yet).
    /// Carried haptic -> generator -> controller -> plant, so the haptic loop can measure the
    /// chain latency from its own command to the plant state that includes its effect.
    pub origin_ns: u64,
    /// Sequence number of that operator command.
    pub origin_seq: u64,
    /// Bit flags, see `FLAG_*`.
    pub flags: u32,
    pub input_count: u32,
    pub inputs: [InputStamp; MAX_INPUTS],
}

/// The session ends with this sample: receivers finish their cycle and exit.
pub const FLAG_END: u32 = 1;
/// At least one input of this sample was stale (held or replaced by a safe value).
pub const FLAG_STALE_INPUT: u32 = 2;
/// The publisher has nothing to command this cycle (it lacks what it computes from): readers
/// treat the sample as missing and hold, as if it had not come (the controller without a
/// valid plant state leaves the vehicles to their on-board hold).
pub const FLAG_WITHHELD: u32 = 4;

impl Header {
    pub fn is_end(&self) -> bool {
        self.flags & FLAG_END != 0
    }
}

/// Operator command from the haptic process (section 4.1.1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::HapticCommand@v5")]
pub struct HapticCommand {
    /// Commanded payload velocity p_dot_hmn (m/s, world).
    pub velocity: [f64; 3],
    /// Commanded roll-pitch-yaw rates v_dot_hmn (rad/s).
    pub rpy_rate: [f64; 3],
    /// Commanded elevation rate P_eta_dot_hmn broadcast to all cables (rad/s).
    pub elevation_rate: f64,
    /// Force rendered on the device (N, device axes), for the record.
    pub feedback_force: [f64; 3],
    /// The same force in world axes (N): what the operator feels, comparable with `velocity`.
    pub feedback_force_world: [f64; 3],
    /// 0 translation, 1 rotation (3-DoF devices switch between the two).
    pub mode: u32,
    /// Device button bit mask as read from the driver.
    pub buttons: u32,
    /// 1 when the driver delivered valid data this cycle; 0 means the command was zeroed.
    pub device_ok: u32,
    pub _pad: u32,
    /// The feedback's energy tank so far (J): the energy the force put into the device, and
    /// its bound, the tank's initial level plus what it extracted. Passive: injected <= bound.
    pub tank_injected_j: f64,
    pub tank_bound_j: f64,
}

/// Reference trajectory from the generator (section 4.2).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("acts::Reference@v5")]
pub struct Reference {
    pub count: u32,
    pub _pad: u32,
    /// x_v,ref: position (m) and roll-pitch-yaw (rad).
    pub position: [f64; 3],
    pub rpy: [f64; 3],
    /// x_dot_ref = [p_dot; omega] (world), x_ddot_ref.
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
    pub acceleration: [f64; 3],
    pub angular_acceleration: [f64; 3],
    /// chi_ref and its derivatives: one anchor (UAV) position per cable.
    pub anchor: [[f64; 3]; MAX_UAVS],
    pub anchor_velocity: [[f64; 3]; MAX_UAVS],
    pub anchor_acceleration: [[f64; 3]; MAX_UAVS],
    /// N_ref: cable directions (world).
    pub cable_direction: [[f64; 3]; MAX_UAVS],
    pub diag: GeneratorDiagnostics,
}

/// Signals of the generator for the paper's plots (Figs. 11, 15).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("acts::GeneratorDiagnostics@v5")]
pub struct GeneratorDiagnostics {
    pub human_velocity: [f64; 3],
    pub obstacle_velocity: [f64; 3],
    pub dib_velocity: [f64; 3],
    pub human_angular_velocity: [f64; 3],
    pub dib_angular_velocity: [f64; 3],
    pub dib_ratio_trn: f64,
    pub dib_ratio_rot: f64,
    pub dib_active_trn: u32,
    pub dib_active_rot: u32,
    pub elevation_des: [f64; MAX_UAVS],
    pub elevation_ref: [f64; MAX_UAVS],
    pub azimuth_des: [f64; MAX_UAVS],
    pub azimuth_ref: [f64; MAX_UAVS],
}

/// The payload part of a reference (world frame; rpy in rad, rates in rad/s): what the
/// controller tracked in a cycle.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("acts::PayloadReference@v5")]
pub struct PayloadReference {
    pub position: [f64; 3],
    pub rpy: [f64; 3],
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
    pub acceleration: [f64; 3],
    pub angular_acceleration: [f64; 3],
}

/// UAV inputs from the controller (section 4.3).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("acts::Actuation@v5")]
pub struct Actuation {
    pub count: u32,
    /// 1 when the tension distribution found a feasible solution this cycle.
    pub tension_feasible: u32,
    /// 1 while the controller tracks its own braking hold (references stale or invalid).
    pub holding: u32,
    pub _pad: u32,
    /// The payload reference tracked this cycle: the generator's, or the braking hold. A
    /// generator that restarts or resumes continues from it, so the reference does not jump.
    pub tracked: PayloadReference,
    /// Collective thrust along body z (N).
    pub thrust: [f64; MAX_UAVS],
    /// Body torque (N m).
    pub torque: [[f64; 3]; MAX_UAVS],
    /// Tensions t_r the controller asked for (N).
    pub tension_ref: [f64; MAX_UAVS],
    /// Desired payload wrench f_r (Eq. 35).
    pub wrench_ref: [f64; 6],
    /// Infeasible tension distributions so far.
    pub infeasible_count: u64,
}

/// State of the whole system: payload, UAVs, cables.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::SystemState@v5")]
pub struct SystemState {
    pub payload_position: [f64; 3],
    pub payload_orientation: [f64; 4],
    pub payload_velocity: [f64; 3],
    pub payload_angular_velocity: [f64; 3],
    pub uav_position: [[f64; 3]; MAX_UAVS],
    pub uav_orientation: [[f64; 4]; MAX_UAVS],
    pub uav_velocity: [[f64; 3]; MAX_UAVS],
    pub uav_angular_velocity: [[f64; 3]; MAX_UAVS],
    pub tension: [f64; MAX_UAVS],
}

/// What the plant publishes every tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::PlantState@v5")]
pub struct PlantState {
    pub count: u32,
    /// 1 while any body touches an obstacle (ground truth).
    pub collision: u32,
    /// Simulated time (s).
    pub time_s: f64,
    /// What the sensors report (with noise): the only part the control processes may use.
    pub measured: SystemState,
    /// Ground truth, for the monitor's evaluation.
    pub truth: SystemState,
    /// Disturbance forces applied this tick (N).
    pub disturbance_payload: [f64; 3],
    pub disturbance_uav: [[f64; 3]; MAX_UAVS],
    /// Clearance to the nearest obstacle (m; +inf encoded as f64::MAX when there is none).
    pub clearance_payload: f64,
    pub clearance_cable: [f64; MAX_UAVS],
    pub clearance_uav: [f64; MAX_UAVS],
    /// Per obstacle, in config order (the first [`MAX_OBSTACLE_CLEARANCES`]): clearance of the
    /// payload, of the nearest cable and of the nearest UAV (m; f64::MAX past the last one).
    pub clearance_obstacle: [[f64; 3]; MAX_OBSTACLE_CLEARANCES],
}

/// Percentiles of one per-cycle quantity, in microseconds.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::Percentiles@v5")]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    pub count: u64,
}

/// Cycle statistics of one process, published periodically and once more at exit (`final_`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("acts::CycleStats@v5")]
pub struct CycleStats {
    /// Process name, NUL padded ASCII.
    pub process: [u8; 16],
    pub cycles: u64,
    pub deadline_misses: u64,
    /// Cycles that ran with at least one stale input.
    pub stale_cycles: u64,
    /// Cycles whose step reported an error (the process then output its safe value).
    pub step_errors: u64,
    pub period_us: f64,
    pub deadline_us: f64,
    pub wake_lateness: Percentiles,
    /// Wake to finish, wall time.
    pub compute: Percentiles,
    /// Wake to finish, the thread's CPU time (what the cycle itself used).
    pub compute_cpu: Percentiles,
    /// The thread's CPU time from one wake-up to the next: the step plus the loop's own work
    /// (waiting, waking, statistics).
    pub cycle_cpu: Percentiles,
    pub input_age: Percentiles,
    /// Operator command to the plant state that includes its effect (haptic only).
    pub chain_latency: Percentiles,
    /// Real-time options in force, see `RT_*`.
    pub rt_flags: u32,
    /// 1 on the last sample a process sends before it exits.
    pub final_: u32,
}

/// A process's liveness, written after every cycle in realtime into the blackboard
/// [`topology::HEARTBEAT_PREFIX`]`<process>/<pid>` (no event: nobody waits for it). The
/// launcher polls it and restarts a process whose cycles stopped (`processes.<name>.stall_ms`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("acts::Heartbeat@v5")]
pub struct Heartbeat {
    /// The publishing process (a restarted process has a new one).
    pub pid: u32,
    /// See `HEARTBEAT_*`.
    pub flags: u32,
    /// Cycles run so far.
    pub cycles: u64,
    /// CLOCK_MONOTONIC ns at the end of the last cycle.
    pub last_cycle_ns: u64,
}

/// The process ran its last cycle (the session ends, or it stops): no more heartbeats.
pub const HEARTBEAT_LAST: u32 = 1;

pub const RT_SCHED_FIFO: u32 = 1;
pub const RT_MLOCKALL: u32 = 2;
pub const RT_AFFINITY: u32 = 4;
pub const RT_TIMER_SLACK: u32 = 8;
pub const RT_CPU_DMA_LATENCY: u32 = 16;
pub const RT_SPIN: u32 = 32;
pub const RT_SCHED_BATCH: u32 = 64;
/// Lockstep on two CPUs: the chain's hand-offs spin (`acts_kit::cycle::SpinHandOff`).
pub const RT_SPIN_HAND_OFF: u32 = 128;

impl CycleStats {
    /// The process name as a string (up to the first NUL).
    pub fn process_name(&self) -> &str {
        let end = self
            .process
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(self.process.len());
        core::str::from_utf8(&self.process[..end]).unwrap_or("?")
    }

    /// Stores `name` (truncated to 16 bytes).
    pub fn set_process_name(&mut self, name: &str) {
        self.process = [0; 16];
        for (d, s) in self.process.iter_mut().zip(name.bytes()) {
            *d = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn process_name_round_trips_and_truncates() {
        let mut s = CycleStats::default();
        s.set_process_name("controller");
        assert_eq!(s.process_name(), "controller");
        s.set_process_name("a-very-long-process-name");
        assert_eq!(s.process_name(), "a-very-long-proc");
    }

    #[test]
    fn samples_fit_shared_memory_budget() {
        // PlantState is the largest sample; keep it well under a page multiple we budget for.
        assert!(core::mem::size_of::<PlantState>() < 8192);
        assert_eq!(core::mem::size_of::<Header>() % 8, 0);
    }

    #[test]
    fn end_flag() {
        let h = Header {
            flags: FLAG_END | FLAG_STALE_INPUT,
            ..Default::default()
        };
        assert!(h.is_end());
        assert!(!Header::default().is_end());
    }
}

/// The layout guard: a fingerprint of every sample's layout, pinned, and the version in every
/// type name.
#[cfg(test)]
mod layout {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    /// One line per type: its name, size and alignment, and each field's offset and declared
    /// type. The destructuring pattern makes the field list exhaustive and the `&$ty` binding
    /// makes each stated type the field's real one: adding, removing or retyping a field does
    /// not compile until it is listed here, and then it changes the fingerprint.
    macro_rules! describe {
        ($t:ident { $($f:ident : $ty:ty),* $(,)? }) => {{
            #[allow(dead_code)]
            fn every_field_listed(v: $t) {
                let $t { $($f: _),* } = v;
            }
            let v = $t::default();
            $(let _: &$ty = &v.$f;)*
            let mut d = format!(
                "{} size {} align {}",
                stringify!($t),
                size_of::<$t>(),
                align_of::<$t>()
            );
            $(d += &format!("; {} @{}: {}", stringify!($f), offset_of!($t, $f), stringify!($ty));)*
            (stringify!($t), type_name_of::<$t>(), d)
        }};
    }

    /// Every type that crosses a process boundary: (short name, iceoryx2 type name, layout).
    fn samples() -> Vec<(&'static str, &'static str, String)> {
        vec![
            describe!(InputStamp {
                seq: u64,
                tick: u64,
                publish_ns: u64
            }),
            describe!(Header {
                seq: u64,
                tick: u64,
                publish_ns: u64,
                origin_ns: u64,
                origin_seq: u64,
                flags: u32,
                input_count: u32,
                inputs: [InputStamp; MAX_INPUTS],
            }),
            describe!(HapticCommand {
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
            }),
            describe!(Reference {
                count: u32,
                _pad: u32,
                position: [f64; 3],
                rpy: [f64; 3],
                velocity: [f64; 3],
                angular_velocity: [f64; 3],
                acceleration: [f64; 3],
                angular_acceleration: [f64; 3],
                anchor: [[f64; 3]; MAX_UAVS],
                anchor_velocity: [[f64; 3]; MAX_UAVS],
                anchor_acceleration: [[f64; 3]; MAX_UAVS],
                cable_direction: [[f64; 3]; MAX_UAVS],
                diag: GeneratorDiagnostics,
            }),
            describe!(GeneratorDiagnostics {
                human_velocity: [f64; 3],
                obstacle_velocity: [f64; 3],
                dib_velocity: [f64; 3],
                human_angular_velocity: [f64; 3],
                dib_angular_velocity: [f64; 3],
                dib_ratio_trn: f64,
                dib_ratio_rot: f64,
                dib_active_trn: u32,
                dib_active_rot: u32,
                elevation_des: [f64; MAX_UAVS],
                elevation_ref: [f64; MAX_UAVS],
                azimuth_des: [f64; MAX_UAVS],
                azimuth_ref: [f64; MAX_UAVS],
            }),
            describe!(PayloadReference {
                position: [f64; 3],
                rpy: [f64; 3],
                velocity: [f64; 3],
                angular_velocity: [f64; 3],
                acceleration: [f64; 3],
                angular_acceleration: [f64; 3],
            }),
            describe!(Actuation {
                count: u32,
                tension_feasible: u32,
                holding: u32,
                _pad: u32,
                tracked: PayloadReference,
                thrust: [f64; MAX_UAVS],
                torque: [[f64; 3]; MAX_UAVS],
                tension_ref: [f64; MAX_UAVS],
                wrench_ref: [f64; 6],
                infeasible_count: u64,
            }),
            describe!(SystemState {
                payload_position: [f64; 3],
                payload_orientation: [f64; 4],
                payload_velocity: [f64; 3],
                payload_angular_velocity: [f64; 3],
                uav_position: [[f64; 3]; MAX_UAVS],
                uav_orientation: [[f64; 4]; MAX_UAVS],
                uav_velocity: [[f64; 3]; MAX_UAVS],
                uav_angular_velocity: [[f64; 3]; MAX_UAVS],
                tension: [f64; MAX_UAVS],
            }),
            describe!(PlantState {
                count: u32,
                collision: u32,
                time_s: f64,
                measured: SystemState,
                truth: SystemState,
                disturbance_payload: [f64; 3],
                disturbance_uav: [[f64; 3]; MAX_UAVS],
                clearance_payload: f64,
                clearance_cable: [f64; MAX_UAVS],
                clearance_uav: [f64; MAX_UAVS],
                clearance_obstacle: [[f64; 3]; MAX_OBSTACLE_CLEARANCES],
            }),
            describe!(Percentiles {
                p50: f64,
                p99: f64,
                p999: f64,
                max: f64,
                count: u64,
            }),
            describe!(CycleStats {
                process: [u8; 16],
                cycles: u64,
                deadline_misses: u64,
                stale_cycles: u64,
                step_errors: u64,
                period_us: f64,
                deadline_us: f64,
                wake_lateness: Percentiles,
                compute: Percentiles,
                compute_cpu: Percentiles,
                cycle_cpu: Percentiles,
                input_age: Percentiles,
                chain_latency: Percentiles,
                rt_flags: u32,
                final_: u32,
            }),
            describe!(Heartbeat {
                pid: u32,
                flags: u32,
                cycles: u64,
                last_cycle_ns: u64,
            }),
        ]
    }

    /// The fingerprint of [`LAYOUT_VERSION`]'s layouts.
    const PINNED_FINGERPRINT: u64 = 0x6fbe_a7d4_4ece_4cce;

    /// FNV-1a, 64 bit: stable across toolchains and platforms (unlike `DefaultHasher`).
    fn fnv1a(text: &str) -> u64 {
        text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

    fn fingerprint() -> (u64, String) {
        let text: Vec<String> = samples().into_iter().map(|(_, _, d)| d).collect();
        let text = text.join("\n");
        (fnv1a(&text), text)
    }

    #[test]
    fn the_layouts_are_the_pinned_ones() {
        let (f, text) = fingerprint();
        assert!(
            f == PINNED_FINGERPRINT,
            "the sample layouts changed (fingerprint {f:#018x}, pinned {PINNED_FINGERPRINT:#018x}).\n\
             A process of another build would misread these samples: bump LAYOUT_VERSION (now {LAYOUT_VERSION}) \
             in shm-types/src/lib.rs, the version in every #[type_name(\"acts::<Type>@v{LAYOUT_VERSION}\")], \
             and set PINNED_FINGERPRINT to {f:#018x}.\nThe layouts now:\n{text}"
        );
    }

    #[test]
    fn every_type_name_carries_the_layout_version() {
        for (short, name, _) in samples() {
            assert_eq!(
                name,
                format!("acts::{short}@v{LAYOUT_VERSION}"),
                "{short}: its #[type_name] must carry LAYOUT_VERSION = {LAYOUT_VERSION}"
            );
        }
    }

    #[test]
    fn the_fingerprint_sees_a_moved_field() {
        let (f, text) = fingerprint();
        // Any change to the text (an offset, a type, a size) changes the hash.
        assert_ne!(f, fnv1a(&text.replacen("@8:", "@16:", 1)));
        assert_ne!(f, fnv1a(&text.replacen("u32", "f32", 1)));
    }
}
