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
//! All types are `#[repr(C)]` and `ZeroCopySend`: they live in shared memory as they are.

use iceoryx2::prelude::ZeroCopySend;

pub mod inject;
pub mod topology;
mod validate;

pub use inject::{Inject, Injection};
pub use validate::{Invalid, MAX_MAGNITUDE, Reason, Validate};

/// Capacity of every per-UAV array.
pub const MAX_UAVS: usize = 16;
/// Obstacles (the config's first ones) whose clearance the plant reports one by one.
pub const MAX_OBSTACLE_CLEARANCES: usize = 32;
/// Capacity of [`Header::inputs`].
pub const MAX_INPUTS: usize = 4;

/// Stamp of one input sample a sample was computed from.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct InputStamp {
    pub seq: u64,
    pub tick: u64,
    /// CLOCK_MONOTONIC ns at which the input was published; 0 when the slot is unused.
    pub publish_ns: u64,
}

/// Header of every sample (iceoryx2 user header).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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
}

/// Reference trajectory from the generator (section 4.2).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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

/// UAV inputs from the controller (section 4.3).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct Actuation {
    pub count: u32,
    /// 1 when the tension distribution found a feasible solution this cycle.
    pub tension_feasible: u32,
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
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    pub count: u64,
}

/// Cycle statistics of one process, published periodically and once more at exit (`final_`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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
    pub compute: Percentiles,
    pub input_age: Percentiles,
    /// Operator command to the plant state that includes its effect (haptic only).
    pub chain_latency: Percentiles,
    /// Real-time options in force, see `RT_*`.
    pub rt_flags: u32,
    /// 1 on the last sample a process sends before it exits.
    pub final_: u32,
}

pub const RT_SCHED_FIFO: u32 = 1;
pub const RT_MLOCKALL: u32 = 2;
pub const RT_AFFINITY: u32 = 4;
pub const RT_TIMER_SLACK: u32 = 8;
pub const RT_CPU_DMA_LATENCY: u32 = 16;
pub const RT_SPIN: u32 = 32;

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
