//! `[realtime]`: scheduling options of the processes, on by default and applied where
//! permitted; the report says which were in force.
//!
//! Slack in ns, spin time in us; `cpu = -1` and `fifo_priority = 0` leave the defaults alone.

use crate::error::{Check, invalid, non_negative};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Realtime {
    /// SCHED_FIFO priority for the timed loops (haptic, plant); 0 leaves SCHED_OTHER.
    pub fifo_priority: i32,
    pub mlockall: bool,
    /// CPU for the timed loops; -1 leaves the affinity alone.
    pub cpu: i32,
    /// Timer slack in ns (the kernel's default is 50 us).
    pub timer_slack_ns: u64,
    /// Hold /dev/cpu_dma_latency at 0 (keeps the CPU out of deep idle).
    pub cpu_dma_latency: bool,
    /// Sleep until this long before the deadline, then spin (us); 0 disables.
    pub spin_us: f64,
    /// Lockstep: the chain's processes pinned under SCHED_BATCH, the monitor off their CPUs
    /// where one is left (with two CPUs or more).
    pub lockstep_pin: bool,
    /// Lockstep, pinned: CPUs the chain claims, 1 or 2; 0 (the default) chooses. With 2 (when
    /// two are free) the chain alternates between them and each process spins for its sample
    /// instead of sleeping: no kernel wake-up on the chain's path. With 1 the chain shares one
    /// CPU and hand-offs sleep. 0: 2 where a CPU is left for a recording monitor (three CPUs
    /// or more) or the monitor does not record, else 1. The launcher's `--lockstep-cpus`
    /// overrides it (1 for lockstep sessions side by side).
    pub lockstep_cpus: u32,
}

/// On by default: each option is applied where the machine permits it and left out (with an
/// info line) where not; set one to 0 / false / -1 to turn it off.
impl Default for Realtime {
    fn default() -> Self {
        Self {
            fifo_priority: 80,
            mlockall: true,
            cpu: -1,
            timer_slack_ns: 1,
            cpu_dma_latency: true,
            spin_us: 50.0,
            lockstep_pin: true,
            lockstep_cpus: 0,
        }
    }
}

impl Realtime {
    pub fn validate(&self) -> Check {
        if !(0..=99).contains(&self.fifo_priority) {
            return Err(invalid(
                "realtime.fifo_priority",
                self.fifo_priority,
                "must be in 0..=99",
            ));
        }
        if self.lockstep_cpus > 2 {
            return Err(invalid(
                "realtime.lockstep_cpus",
                self.lockstep_cpus,
                "must be 0 (choose), 1 or 2",
            ));
        }
        non_negative("realtime.spin_us", self.spin_us)
    }
}
