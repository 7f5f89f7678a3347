//! Real-time options, applied when the config asks and the system permits. Each one that is
//! in force sets a bit of `acts_shm_types::RT_*`, which the report prints.

use acts_config::Realtime;
use acts_shm_types as shm;

/// Keeps `/dev/cpu_dma_latency` open (closing it releases the request).
#[derive(Debug, Default)]
pub struct RtGuard {
    _dma: Option<std::fs::File>,
    pub flags: u32,
}

/// Applies the options for a timed loop (`timed` = haptic, plant, machine floor) or for an
/// input-driven process (only timer slack, mlockall and the FIFO priority minus one).
pub fn apply(rt: &Realtime, timed: bool) -> RtGuard {
    let mut g = RtGuard::default();
    if rt.timer_slack_ns > 0 {
        // SAFETY: prctl with PR_SET_TIMERSLACK takes an integer argument and touches no memory.
        let rc =
            unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, rt.timer_slack_ns as libc::c_ulong) };
        if rc == 0 {
            g.flags |= shm::RT_TIMER_SLACK;
        } else {
            tracing::warn!("timer slack {} ns not applied", rt.timer_slack_ns);
        }
    }
    if rt.mlockall {
        // SAFETY: mlockall takes flags only.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            g.flags |= shm::RT_MLOCKALL;
        } else {
            tracing::warn!("mlockall refused: {}", std::io::Error::last_os_error());
        }
    }
    if rt.fifo_priority > 0 {
        let prio = if timed {
            rt.fifo_priority
        } else {
            (rt.fifo_priority - 1).max(1)
        };
        let param = libc::sched_param {
            sched_priority: prio,
        };
        // SAFETY: param lives across the call; pid 0 is the calling thread.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            g.flags |= shm::RT_SCHED_FIFO;
        } else {
            tracing::warn!(
                "SCHED_FIFO {prio} refused: {}",
                std::io::Error::last_os_error()
            );
        }
    }
    if timed && rt.cpu >= 0 {
        // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET write only into it, and
        // sched_setaffinity reads it for the calling thread.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_ZERO(&mut set);
            libc::CPU_SET(rt.cpu as usize, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc == 0 {
            g.flags |= shm::RT_AFFINITY;
        } else {
            tracing::warn!(
                "affinity to cpu {} refused: {}",
                rt.cpu,
                std::io::Error::last_os_error()
            );
        }
    }
    if timed && rt.cpu_dma_latency {
        use std::io::Write;
        match std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/cpu_dma_latency")
        {
            Ok(mut f) => {
                if f.write_all(&0i32.to_ne_bytes()).is_ok() {
                    g.flags |= shm::RT_CPU_DMA_LATENCY;
                    g._dma = Some(f);
                }
            }
            Err(e) => tracing::warn!("/dev/cpu_dma_latency: {e}"),
        }
    }
    if timed && rt.spin_us > 0.0 {
        g.flags |= shm::RT_SPIN;
    }
    g
}

/// Names of the options in `flags`, for reports.
pub fn describe(flags: u32) -> Vec<&'static str> {
    [
        (shm::RT_SCHED_FIFO, "sched_fifo"),
        (shm::RT_MLOCKALL, "mlockall"),
        (shm::RT_AFFINITY, "cpu_affinity"),
        (shm::RT_TIMER_SLACK, "timer_slack"),
        (shm::RT_CPU_DMA_LATENCY, "cpu_dma_latency"),
        (shm::RT_SPIN, "spin"),
    ]
    .into_iter()
    .filter(|(b, _)| flags & b != 0)
    .map(|(_, n)| n)
    .collect()
}
