//! Monotonic time and the absolute-deadline timer.
//!
//! The 1 kHz loops sleep with `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to the next
//! deadline (never a relative sleep, never a WaitSet interval: those round to whole ms), and
//! optionally spin for the last `spin_ns` (shared/notes.md: p99 <= 0.1 us at ~7% CPU).

/// `clock_gettime(clock)` in nanoseconds.
fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; both clocks used here
    // (CLOCK_MONOTONIC, the calling thread's CPU clock) always exist.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// CLOCK_MONOTONIC in nanoseconds (~19 ns per call here).
pub fn now_ns() -> u64 {
    clock_ns(libc::CLOCK_MONOTONIC)
}

/// CPU time this thread has used, in nanoseconds (a system call: not in the vDSO). A cycle's
/// CPU time is its compute without the time other threads ran in between: on a shared CPU
/// (lockstep pinning) the wall time from wake to finish also counts the successor that
/// preempted it.
pub fn thread_cpu_ns() -> u64 {
    clock_ns(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// Sleeps until the absolute CLOCK_MONOTONIC instant `deadline_ns` (retries on EINTR).
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: the timespec is valid for the call; a null remainder is allowed with
        // TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Periodic absolute-deadline timer.
#[derive(Debug, Clone)]
pub struct PeriodicTimer {
    period_ns: u64,
    spin_ns: u64,
    next_ns: u64,
}

impl PeriodicTimer {
    /// First deadline one period from now.
    pub fn new(period_ns: u64, spin_ns: u64) -> Self {
        Self {
            period_ns,
            spin_ns,
            next_ns: now_ns() + period_ns,
        }
    }

    /// Deadlines on the machine-wide grid `k * period_ns + phase_ns` of CLOCK_MONOTONIC (the
    /// first at least one period from now), so that loops in different processes with the same
    /// period keep a fixed phase to each other without exchanging anything.
    pub fn aligned(period_ns: u64, phase_ns: u64, spin_ns: u64) -> Self {
        let period_ns = period_ns.max(1);
        let phase_ns = phase_ns % period_ns;
        Self {
            period_ns,
            spin_ns,
            next_ns: next_on_grid(now_ns() + period_ns, period_ns, phase_ns),
        }
    }

    /// Waits for the next deadline and returns it (the cycle's release time). When the loop
    /// has fallen more than a period behind, deadlines are skipped rather than bunched up.
    pub fn wait(&mut self) -> u64 {
        let deadline = self.next_ns;
        if self.spin_ns > 0 {
            sleep_until_ns(deadline.saturating_sub(self.spin_ns));
            while now_ns() < deadline {
                std::hint::spin_loop();
            }
        } else {
            sleep_until_ns(deadline);
        }
        self.next_ns += self.period_ns;
        let now = now_ns();
        if now > self.next_ns {
            let behind = (now - self.next_ns) / self.period_ns + 1;
            self.next_ns += behind * self.period_ns;
        }
        deadline
    }
}

/// The first instant `>= t` of the grid `k * period + phase` (`phase < period`).
fn next_on_grid(t: u64, period: u64, phase: u64) -> u64 {
    let k = t.saturating_sub(phase).div_ceil(period);
    k * period + phase
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thread_cpu_clock_counts_work_not_sleep() {
        let (c0, t0) = (thread_cpu_ns(), now_ns());
        std::thread::sleep(std::time::Duration::from_millis(30));
        let slept = thread_cpu_ns() - c0;
        assert!(slept < 10_000_000, "30 ms asleep used {slept} ns of CPU");
        let c1 = thread_cpu_ns();
        while now_ns() - t0 < 60_000_000 {
            std::hint::spin_loop();
        }
        let spun = thread_cpu_ns() - c1;
        // 30 ms of spinning; only a machine that ran us for under a sixth of it would fail.
        assert!(spun > 5_000_000, "30 ms of spinning used {spun} ns of CPU");
    }

    #[test]
    fn aligned_timers_release_on_their_phase_of_the_common_grid() {
        assert_eq!(next_on_grid(5_000_000, 1_000_000, 300_000), 5_300_000);
        assert_eq!(next_on_grid(5_300_000, 1_000_000, 300_000), 5_300_000);
        assert_eq!(next_on_grid(5_300_001, 1_000_000, 300_000), 6_300_000);
        let mut haptic = PeriodicTimer::aligned(1_000_000, 0, 0);
        let mut plant = PeriodicTimer::aligned(1_000_000, 300_000, 0);
        for _ in 0..3 {
            assert_eq!(haptic.wait() % 1_000_000, 0);
            assert_eq!(plant.wait() % 1_000_000, 300_000);
        }
    }

    #[test]
    fn monotonic_and_sleeps_at_least_to_the_deadline() {
        let a = now_ns();
        let d = a + 2_000_000;
        sleep_until_ns(d);
        let b = now_ns();
        assert!(b >= d, "woke {} ns early", d - b);
    }

    #[test]
    fn timer_releases_on_the_period_grid() {
        let mut t = PeriodicTimer::new(1_000_000, 0);
        let r0 = t.wait();
        let r1 = t.wait();
        // Releases are on the grid even if a wake-up was late.
        assert_eq!((r1 - r0) % 1_000_000, 0);
        assert!(now_ns() >= r1);
    }
}
