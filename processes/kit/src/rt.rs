//! Real-time options, applied when the config asks and the system permits. Each one that is
//! in force sets a bit of `acts_shm_types::RT_*`, which the report prints.

use acts_config::Realtime;
use acts_shm_types as shm;

/// Keeps `/dev/cpu_dma_latency` open (closing it releases the request).
#[derive(Debug, Default)]
pub struct RtGuard {
    _dma: Option<std::fs::File>,
    pub flags: u32,
    /// Lockstep: how many CPUs the chain was pinned across (0: not pinned).
    pub chain_cpus: usize,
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
            tracing::info!(
                "mlockall not permitted here ({}): running without it",
                std::io::Error::last_os_error()
            );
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
            tracing::info!(
                "SCHED_FIFO {prio} not permitted here ({}): running without it",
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
        match hold_cpu_dma_latency() {
            Ok(f) => {
                g._dma = Some(f);
                g.flags |= shm::RT_CPU_DMA_LATENCY;
            }
            Err(e) => tracing::info!("{e}: running without it"),
        }
    }
    if timed && rt.spin_us > 0.0 {
        g.flags |= shm::RT_SPIN;
    }
    g
}

/// Asks the kernel to keep every CPU out of idle states with an exit latency above 0 for as
/// long as the returned file stays open (PM QoS, machine-wide: what cyclictest does). An
/// event wake-up then costs ~6 us instead of ~35 us on this kind of VM.
pub fn hold_cpu_dma_latency() -> Result<std::fs::File, String> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map_err(|e| format!("/dev/cpu_dma_latency: {e}"))?;
    f.write_all(&0i32.to_ne_bytes())
        .map_err(|e| format!("/dev/cpu_dma_latency: {e}"))?;
    Ok(f)
}

/// The CPUs this process may run on (`sched_getaffinity`), in ascending order.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: cpu_set_t is plain data; sched_getaffinity writes only the set passed and
    // CPU_ISSET only reads it.
    unsafe {
        let mut allowed: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut allowed) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &allowed))
            .collect()
    }
}

/// A lockstep session's CPUs: the ones its chain runs on, held for the session's life so that
/// another lockstep session on this machine (`evaluate.sh --suite --jobs 2`, a second user)
/// takes different ones. Each claim is an abstract Unix socket named after its CPU: the kernel
/// frees it when the launcher exits, however it exits, and it leaves no file behind.
#[derive(Debug)]
pub struct CpuClaim {
    /// One CPU (the chain shares it, hand-offs sleep) or two (the chain alternates between
    /// them, hand-offs spin: [`LockstepPin`]).
    pub cpus: Vec<usize>,
    /// Empty: every CPU was taken, this session shares `cpus` with another one.
    held: Vec<std::os::unix::net::UnixListener>,
}

impl CpuClaim {
    pub fn shared(&self) -> bool {
        self.held.is_empty()
    }
}

/// Claims up to `want` (1 or 2) free CPUs for a lockstep chain, the last allowed ones first
/// (the kernel puts other work on low CPUs first). Two only when two are free: a session that
/// finds one takes that one. `None` with fewer than two CPUs: nothing is pinned then.
pub fn claim_lockstep_cpus(want: usize) -> Option<CpuClaim> {
    use std::os::linux::net::SocketAddrExt;
    use std::os::unix::net::{SocketAddr, UnixListener};
    let cpus = allowed_cpus();
    if cpus.len() < 2 {
        return None;
    }
    let mut claim = CpuClaim {
        cpus: Vec::new(),
        held: Vec::new(),
    };
    for &cpu in cpus.iter().rev() {
        if claim.cpus.len() == want.clamp(1, 2) {
            break;
        }
        let name = format!("acts-lockstep-cpu-{cpu}");
        if let Ok(l) = SocketAddr::from_abstract_name(name.as_bytes())
            .and_then(|a| UnixListener::bind_addr(&a))
        {
            claim.cpus.push(cpu);
            claim.held.push(l);
        }
    }
    if claim.cpus.is_empty() {
        claim.cpus.push(*cpus.last()?);
    }
    Some(claim)
}

/// Where a lockstep process runs: a chain process by its place in the chain, the monitor off
/// the chain's CPUs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LockstepPin {
    /// The chain process at this index of `topology::PROCESSES`.
    Chain(usize),
    Monitor,
}

/// Lockstep: pins the chain's processes to the session's CPUs (`cpus`, the launcher's claim;
/// none given: the last CPU this process may use) and the monitor to the other CPUs. With
/// fewer than two CPUs nothing is pinned.
///
/// One CPU: only one process of the chain works at a time, so each hand-off is a local
/// wake-up onto a CPU whose caches hold the samples, and the monitor's recording no longer
/// takes that CPU from the chain. Two CPUs: the chain alternates between them (chain index
/// modulo two), so that a process's successor can spin for its sample on the other CPU while
/// it works (`wake::Word::announce`); the monitor then shares them.
///
/// The chain's processes also run SCHED_BATCH (no privilege needed): a woken batch task does
/// not preempt the one that woke it, so a process publishes, finishes its cycle and blocks
/// before its successor runs: one context switch per hand-off instead of two, and a step's
/// wall time no longer counts the successor's.
pub fn pin_for_lockstep(who: LockstepPin, cpus: &[usize]) -> RtGuard {
    let mut g = RtGuard::default();
    let allowed = allowed_cpus();
    let mut chain: Vec<usize> = cpus
        .iter()
        .copied()
        .filter(|c| allowed.contains(c))
        .collect();
    chain.sort_unstable();
    chain.dedup();
    if chain.is_empty() {
        chain.extend(allowed.last().copied());
    }
    if allowed.len() >= 2 && !chain.is_empty() {
        let set: Vec<usize> = match who {
            LockstepPin::Chain(i) => vec![chain[i % chain.len()]],
            LockstepPin::Monitor => allowed
                .iter()
                .copied()
                .filter(|c| !chain.contains(c))
                .collect(),
        };
        if !set.is_empty() && pin_to_set(&set) {
            g.flags |= shm::RT_AFFINITY;
            g.chain_cpus = chain.len();
        }
    }
    if matches!(who, LockstepPin::Chain(_)) {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: sets the calling thread's policy from a valid sched_param.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_BATCH, &param) } == 0 {
            g.flags |= shm::RT_SCHED_BATCH;
        }
    }
    g
}

/// Pins the calling thread (and the threads it starts later) to `cpus`; false when refused.
pub(crate) fn pin_to_set(cpus: &[usize]) -> bool {
    // SAFETY: cpu_set_t is plain data; CPU_SET writes only the set passed (each CPU checked
    // below CPU_SETSIZE) and sched_setaffinity reads it for the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus.iter().filter(|&&c| c < libc::CPU_SETSIZE as usize) {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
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
        (shm::RT_SCHED_BATCH, "sched_batch"),
        (shm::RT_SPIN_HAND_OFF, "spin_hand_off"),
    ]
    .into_iter()
    .filter(|(b, _)| flags & b != 0)
    .map(|(_, n)| n)
    .collect()
}

/// What this machine permits of the real-time options (`scripts/rt-check.sh`), found by
/// trying each: SCHED_FIFO and the affinity on a scratch thread, mlockall on the process and
/// undone at once (so call it before locking anything else).
#[derive(Debug, Clone)]
pub struct Probe {
    /// The kernel's preemption model, as the kernel states it.
    pub preemption: String,
    /// SCHED_FIFO: Ok(highest priority) or why not.
    pub sched_fifo: Result<i32, String>,
    /// RT throttling: runtime and period (us) of `/proc/sys/kernel/sched_rt_*`, if readable.
    pub rt_throttling: Option<(i64, i64)>,
    pub mlockall: Result<(), String>,
    /// CPU affinity: Ok(CPUs this process may run on) or why not.
    pub affinity: Result<usize, String>,
    pub cpu_dma_latency: Result<(), String>,
}

impl Probe {
    /// Whether every option the launcher applies by default is permitted.
    pub fn all_permitted(&self) -> bool {
        self.sched_fifo.is_ok()
            && self.mlockall.is_ok()
            && self.affinity.is_ok()
            && self.cpu_dma_latency.is_ok()
    }
}

fn last_error() -> String {
    std::io::Error::last_os_error().to_string()
}

/// The preemption model: `/sys/kernel/realtime` (PREEMPT_RT), the dynamic model in force
/// (`/sys/kernel/debug/sched/preempt`, the bracketed entry), else the kernel's version string.
fn preemption() -> String {
    if std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1") {
        return "PREEMPT_RT (fully preemptible)".into();
    }
    let read = |f: &str| {
        std::fs::read_to_string(format!("/proc/sys/kernel/{f}"))
            .map(|s| s.trim().to_string())
            .unwrap_or_default()
    };
    let version = format!("{} {}", read("osrelease"), read("version"));
    if let Ok(s) = std::fs::read_to_string("/sys/kernel/debug/sched/preempt")
        && let Some(model) = s
            .split_whitespace()
            .find(|w| w.starts_with('('))
            .map(|w| w.trim_matches(|c| c == '(' || c == ')').to_string())
    {
        return format!("{model} (dynamic; kernel {version})");
    }
    match ["PREEMPT_RT", "PREEMPT_DYNAMIC", "PREEMPT_LAZY", "PREEMPT"]
        .into_iter()
        .find(|m| version.contains(m))
    {
        Some("PREEMPT_DYNAMIC") => format!(
            "PREEMPT_DYNAMIC, the model in force not readable (mount debugfs for \
             /sys/kernel/debug/sched/preempt); kernel {version}"
        ),
        Some(m) => format!("{m} (kernel {version})"),
        None => format!("none stated (voluntary or none; kernel {version})"),
    }
}

fn rt_throttling() -> Option<(i64, i64)> {
    let read = |f: &str| {
        std::fs::read_to_string(format!("/proc/sys/kernel/{f}"))
            .ok()?
            .trim()
            .parse::<i64>()
            .ok()
    };
    Some((read("sched_rt_runtime_us")?, read("sched_rt_period_us")?))
}

/// Tries SCHED_FIFO at the highest priority and an affinity to one CPU on a scratch thread
/// (the policy is per thread, so this process keeps its own).
fn try_on_thread() -> (Result<i32, String>, Result<usize, String>) {
    std::thread::spawn(|| {
        // SAFETY: plain queries and settings of the calling thread; `param` and `set` live
        // across the calls that read them.
        unsafe {
            let max = libc::sched_get_priority_max(libc::SCHED_FIFO);
            let param = libc::sched_param {
                sched_priority: max,
            };
            let fifo = if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 {
                Ok(max)
            } else {
                Err(last_error())
            };
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            let affinity = if libc::sched_getaffinity(
                0,
                std::mem::size_of::<libc::cpu_set_t>(),
                &mut set,
            ) != 0
            {
                Err(last_error())
            } else {
                let n = libc::CPU_COUNT(&set) as usize;
                let first = (0..libc::CPU_SETSIZE as usize)
                    .find(|&c| libc::CPU_ISSET(c, &set))
                    .unwrap_or(0);
                let mut one: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(first, &mut one);
                if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &one) == 0 {
                    Ok(n)
                } else {
                    Err(last_error())
                }
            };
            (fifo, affinity)
        }
    })
    .join()
    .unwrap_or_else(|_| {
        (
            Err("probe thread failed".into()),
            Err("probe thread failed".into()),
        )
    })
}

/// Finds out which real-time options this machine permits.
pub fn probe() -> Probe {
    let (sched_fifo, affinity) = try_on_thread();
    // SAFETY: mlockall and munlockall take flags only.
    let mlockall = if unsafe { libc::mlockall(libc::MCL_CURRENT) } == 0 {
        // SAFETY: as above.
        unsafe { libc::munlockall() };
        Ok(())
    } else {
        Err(last_error())
    };
    let cpu_dma_latency = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map(drop)
        .map_err(|e| e.to_string());
    Probe {
        preemption: preemption(),
        sched_fifo,
        rt_throttling: rt_throttling(),
        mlockall,
        affinity,
        cpu_dma_latency,
    }
}

/// Phase of the bare timers that measure the machine floor (ns): half a period from the
/// haptic loop, off the kernel's tick like the session's loops.
pub const FLOOR_PHASE_NS: u64 = 500_000;

/// Lateness (wake-up minus deadline) of a bare 1 kHz absolute-deadline timer on the
/// machine-wide grid for `cycles` periods, with `rt`'s options for a timed loop in force on
/// this thread: the floor a timed loop of this machine can reach. Returns it with the flags of
/// the options that were in force; the process-wide mlockall is undone afterwards.
pub fn timer_floor(rt: &Realtime, cycles: u64) -> (crate::stats::Hist, u32) {
    let rt = rt.clone();
    std::thread::spawn(move || {
        let g = apply(&rt, true);
        let spin_ns = (rt.spin_us * 1e3) as u64;
        let mut h = crate::stats::Hist::new();
        let mut t = crate::clock::PeriodicTimer::aligned(1_000_000, FLOOR_PHASE_NS, spin_ns);
        for _ in 0..cycles {
            let release = t.wait();
            h.record_ns(crate::clock::now_ns().saturating_sub(release));
        }
        if g.flags & shm::RT_MLOCKALL != 0 {
            // SAFETY: munlockall takes no arguments.
            unsafe { libc::munlockall() };
        }
        (h, g.flags)
    })
    .join()
    .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The claims are machine-wide: the tests that take them run one at a time.
    static CLAIMS: std::sync::Mutex<()> = std::sync::Mutex::new(());

    #[test]
    fn each_lockstep_session_claims_its_own_cpu_until_none_is_left() {
        let _g = CLAIMS.lock().unwrap_or_else(|e| e.into_inner());
        let n = allowed_cpus().len();
        let Some(first) = claim_lockstep_cpus(1) else {
            assert!(n < 2, "{n} CPUs but no claim");
            return;
        };
        // Other sessions on this machine may hold some CPUs: claim until one is shared.
        let mut claims = vec![first];
        while !claims.last().expect("one claim").shared() {
            assert!(claims.len() <= n, "more claims than CPUs ({n})");
            claims.push(claim_lockstep_cpus(1).expect("a claim"));
        }
        let mut held: Vec<usize> = claims
            .iter()
            .filter(|c| !c.shared())
            .flat_map(|c| c.cpus.clone())
            .collect();
        held.sort_unstable();
        held.dedup();
        assert_eq!(
            held.len(),
            claims.len() - 1,
            "a CPU claimed twice: {claims:?}"
        );
        // A session's end frees its CPU for the next one.
        let freed = claims.remove(0);
        if !freed.shared() {
            let cpu = freed.cpus[0];
            drop(freed);
            let again = claim_lockstep_cpus(1).expect("a claim");
            assert!(
                !again.shared() && again.cpus == [cpu],
                "{again:?} after freeing {cpu}"
            );
        }
    }

    #[test]
    fn a_session_that_wants_two_cpus_takes_two_free_ones_or_what_is_left() {
        let _g = CLAIMS.lock().unwrap_or_else(|e| e.into_inner());
        let n = allowed_cpus().len();
        let Some(pair) = claim_lockstep_cpus(2) else {
            assert!(n < 2, "{n} CPUs but no claim");
            return;
        };
        if pair.shared() {
            return; // every CPU is another session's now
        }
        let mut cpus = pair.cpus.clone();
        cpus.dedup();
        assert_eq!(cpus, pair.cpus, "one CPU twice in {pair:?}");
        assert!(pair.cpus.len() <= 2);
        // Nothing a second session wants is among the first one's CPUs.
        if let Some(next) = claim_lockstep_cpus(2).filter(|c| !c.shared()) {
            assert!(
                next.cpus.iter().all(|c| !pair.cpus.contains(c)),
                "{next:?} overlaps {pair:?}"
            );
        }
    }
}
