//! The lockstep hand-off floor: a ring of four processes, as the chain's, that do nothing but
//! pass a PlantState on, each woken the way the kit wakes a lockstep process.
//!
//! Each member pins itself as a lockstep chain process does (`rt::pin_for_lockstep`: one CPU,
//! SCHED_BATCH), subscribes to the previous member and publishes to the next; the first one
//! starts the ring. A round is four hand-offs, one lockstep tick's worth. What a tick of the
//! session costs beyond the four steps' compute (`scripts/bench-lockstep.sh`) set beside this
//! says how much of it the kit adds above the IPC.
//!
//! Then the same ring with the wake words alone (`acts_kit::wake`: a futex per member in one
//! shared page), no sample: the kernel's floor. The gap between the two rings is what the
//! sample path (iceoryx2's loan, send, receive and the kit's validation) costs.
//!
//! Then the spinning ring: the members alternate between two CPUs; each, after its hand-off,
//! wakes the member after next (on its own CPU) to spin for the sample the next member is
//! making (`Word::announce`, `Word::spin`): a hand-off without the kernel on its path.
//!
//! Last the yielding ring: the four members on one CPU, each waiting for its word with
//! `sched_yield` (SCHED_FIFO at one priority where permitted, so that a yield passes the CPU to
//! the next member in the queue): no wake-up, only the switch from one process to the next.
//! That is the floor of any hand-off between processes that share a CPU.
//!
//! `--step-us W` makes every member work W us per round (a step's compute), so that the
//! spinning ring's early wake-up has something to hide behind; the rows give the cost per
//! hand-off beyond that work.
//!
//!   cargo bench -p acts-kit --bench ring [-- --rounds N --step-us W]    (20,000 and 0)

use acts_kit::{InputPort, Mode, Session};
use acts_shm_types::{Header, PlantState};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MEMBERS: usize = 4;
const MEMBER_ENV: &str = "ACTS_RING_MEMBER";

fn fail(what: &str) -> ! {
    eprintln!("ring: {what}");
    std::process::exit(1)
}

/// The service member `i` reads; member `i` publishes `service(i + 1)`.
fn service(i: usize) -> String {
    format!("bench/ring/{}", i % MEMBERS)
}

/// One member: `rounds` times, waits for the previous member's sample, then passes it on.
/// The first member sends first and prints the wall time of the rounds (us).
fn member(session: &str, me: usize, rounds: u64, step: Duration) {
    let rt = acts_kit::rt::pin_for_lockstep(acts_kit::rt::LockstepPin::Chain(0), &[]);
    let s = Session::open(session, &format!("ring-{me}"), Mode::Lockstep)
        .unwrap_or_else(|e| fail(&format!("member {me}: session: {e}")));
    let mut out = s
        .publish::<PlantState>(&service(me + 1), 1)
        .unwrap_or_else(|e| fail(&format!("member {me}: publish: {e}")));
    let input = s
        .subscribe::<PlantState>(&service(me), acts_kit::ipc::CONTROL_BUFFER)
        .unwrap_or_else(|e| fail(&format!("member {me}: subscribe: {e}")));
    let shutdown = acts_kit::shutdown::Shutdown::manual();
    acts_kit::ipc::ready_barrier(&[&out], &[&input], Duration::from_secs(20), &shutdown)
        .unwrap_or_else(|e| fail(&format!("member {me}: ready barrier: {e}")));
    let mut seen = None;
    let next = |seen: &mut Option<u64>| loop {
        input
            .refresh()
            .unwrap_or_else(|e| fail(&format!("member {me}: {e}")));
        if let Some(h) = input.arrival()
            && Some(h.seq) != *seen
        {
            *seen = Some(h.seq);
            return;
        }
        input
            .wait_notified(Duration::from_millis(50))
            .unwrap_or_else(|e| fail(&format!("member {me}: {e}")));
    };
    let t0 = Instant::now();
    for round in 0..rounds {
        if me != 0 || round > 0 {
            next(&mut seen);
        }
        busy(step);
        out.publish(Header::default(), |x| x.count = 8)
            .unwrap_or_else(|e| fail(&format!("member {me}: publish: {e}")));
    }
    if me == 0 {
        next(&mut seen);
        let options = acts_kit::rt::describe(rt.flags);
        println!("{} {}", t0.elapsed().as_secs_f64() * 1e6, options.join(","));
    }
}

/// How a member of a ring of wake words waits for its word.
#[derive(Clone, Copy, PartialEq)]
enum Wait {
    /// The bare ring: `FUTEX_WAIT` on one CPU.
    Futex,
    /// The spinning ring. Member `i` is pinned as the chain's process `i` on two CPUs
    /// (`rt::pin_for_lockstep` with the last two CPUs: they alternate). Having passed its
    /// sample on, it announces (`Word::announce`) to the member after next, which runs on its
    /// own CPU, that a sample for it is on the way; that member, woken, spins for it
    /// (`Word::spin`) while the next member works on the other CPU. The announcement's system
    /// call is made off the chain's path, after the hand-off.
    Spin,
    /// The yielding ring: all four on one CPU, at one SCHED_FIFO priority where permitted
    /// (else as the chain, SCHED_BATCH), yielding the CPU until the word moves.
    Yield,
}

/// A member of a ring of the kit's wake words (`acts_kit::wake`), no sample. Timed from the
/// first sample back: by then every member runs at its policy (one still starting under
/// SCHED_BATCH beside SCHED_FIFO members gets the CPU only when they are throttled).
fn word_member(session: &str, me: usize, rounds: u64, step: Duration, how: Wait) {
    let mut rt = if how == Wait::Spin {
        let cpus = acts_kit::rt::allowed_cpus();
        let pair = &cpus[cpus.len().saturating_sub(2)..];
        let rt = acts_kit::rt::pin_for_lockstep(acts_kit::rt::LockstepPin::Chain(me), pair);
        if rt.chain_cpus != 2 {
            fail("the spinning ring needs two CPUs");
        }
        rt
    } else {
        acts_kit::rt::pin_for_lockstep(acts_kit::rt::LockstepPin::Chain(0), &[])
    };
    if how == Wait::Yield {
        let param = libc::sched_param { sched_priority: 10 };
        // SAFETY: sets this process's own policy; `param` outlives the call.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
            rt.flags = (rt.flags & !acts_shm_types::RT_SCHED_BATCH) | acts_shm_types::RT_SCHED_FIFO;
        }
    }
    let page = acts_kit::wake::WakePage::open(session)
        .unwrap_or_else(|e| fail(&format!("member {me}: {e}")));
    // The four names hash to four words (a shared word would merge two counters).
    let (mine, next) = (page.word(&service(me)), page.word(&service(me + 1)));
    let after_next = page.word(&service(me + 2));
    // A new session's page is zero; each member counts the wakes of its own word.
    let mut seen = 0u32;
    let wait = |seen: &mut u32| {
        // A member that never comes must not leave the others spinning at SCHED_FIFO.
        let give_up = Instant::now() + Duration::from_secs(10);
        let mut polls = 0u32;
        while mine.arm() == *seen {
            if how == Wait::Yield {
                // SAFETY: a system call without arguments.
                unsafe { libc::sched_yield() };
                polls = polls.wrapping_add(1);
                if polls.is_multiple_of(4096) && Instant::now() > give_up {
                    fail(&format!("member {me}: no sample within 10 s"));
                }
                continue;
            }
            mine.wait(*seen, Duration::from_millis(50))
                .unwrap_or_else(|e| fail(&format!("member {me}: futex wait: {e}")));
            if how == Wait::Spin {
                // Woken (announced, or by the sample itself): spin for the sample.
                mine.spin(*seen, SPIN);
            }
        }
        *seen = seen.wrapping_add(1);
    };
    let mut t0 = Instant::now();
    for round in 0..rounds {
        if me != 0 || round > 0 {
            wait(&mut seen);
        }
        if me == 0 && round == 1 {
            t0 = Instant::now();
        }
        busy(step);
        next.wake();
        if how == Wait::Spin {
            // The member after next runs on this CPU: it spins there, once this one sleeps,
            // for the sample the next member is about to make.
            after_next.announce();
        }
    }
    if me == 0 {
        wait(&mut seen);
        let options = acts_kit::rt::describe(rt.flags);
        // Scaled to `rounds` rounds, as the kit ring reports.
        let timed = rounds.saturating_sub(1).max(1) as f64;
        let us = t0.elapsed().as_secs_f64() * 1e6 * rounds as f64 / timed;
        println!("{us} {}", options.join(","));
    }
}

/// How long an announced member spins before it sleeps.
const SPIN: Duration = Duration::from_micros(500);

/// Works (spins) for `d`: a step's compute.
fn busy(d: Duration) {
    let t = Instant::now();
    while t.elapsed() < d {
        std::hint::spin_loop();
    }
}

/// Runs the ring of `kind` ("kit", "futex", "spin" or "yield") with four child processes of this binary and
/// returns the wall time of `rounds` rounds (us) and the options in force.
fn ring(kind: &str, session: &str, rounds: u64, step_us: u64) -> (f64, String) {
    let exe = std::env::current_exe().unwrap_or_else(|e| fail(&format!("own path: {e}")));
    let children: Vec<_> = (0..MEMBERS)
        .map(|me| {
            Command::new(&exe)
                .env(MEMBER_ENV, format!("{kind}:{session}:{me}"))
                .args(["--rounds", &rounds.to_string()])
                .args(["--step-us", &step_us.to_string()])
                .stdout(Stdio::piped())
                .spawn()
                .unwrap_or_else(|e| fail(&format!("member {me}: {e}")))
        })
        .collect();
    let mut first = String::new();
    for (me, c) in children.into_iter().enumerate() {
        let o = c
            .wait_with_output()
            .unwrap_or_else(|e| fail(&format!("member {me}: {e}")));
        if !o.status.success() {
            fail(&format!("{kind} ring: member {me} failed ({})", o.status));
        }
        if me == 0 {
            first = String::from_utf8_lossy(&o.stdout).into_owned();
        }
    }
    let mut words = first.split_whitespace();
    let wall_us: f64 = words
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| fail("the first member printed nothing"));
    (wall_us, words.next().unwrap_or("none").to_string())
}

/// The whole number after `flag` in `args`, within `range`; `default` without the flag.
fn number(args: &[String], flag: &str, range: std::ops::RangeInclusive<u64>, default: u64) -> u64 {
    let Some(s) = args
        .iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1))
    else {
        return default;
    };
    s.parse::<u64>()
        .ok()
        .filter(|n| range.contains(n))
        .unwrap_or_else(|| {
            fail(&format!(
                "{flag} {s}: a whole number in {}..={}",
                range.start(),
                range.end()
            ))
        })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds = number(&args, "--rounds", 1..=10_000_000, 20_000);
    let step_us = number(&args, "--step-us", 0..=1_000, 0);
    let step = Duration::from_micros(step_us);
    if let Ok(v) = std::env::var(MEMBER_ENV) {
        let mut parts = v.splitn(3, ':');
        let (kind, session, me) = match (parts.next(), parts.next(), parts.next()) {
            (Some(k), Some(s), Some(m)) => (
                k,
                s,
                m.parse()
                    .unwrap_or_else(|_| fail(&format!("{MEMBER_ENV}={v}: bad index"))),
            ),
            _ => fail(&format!("{MEMBER_ENV}={v}: want KIND:SESSION:INDEX")),
        };
        match kind {
            "futex" => word_member(session, me, rounds, step, Wait::Futex),
            "spin" => word_member(session, me, rounds, step, Wait::Spin),
            "yield" => word_member(session, me, rounds, step, Wait::Yield),
            _ => member(session, me, rounds, step),
        }
        return;
    }
    let mut rows = Vec::new();
    for (kind, what) in [
        ("kit", "kit (iceoryx2 sample + wake word)"),
        ("futex", "wake words alone (futex)"),
        ("spin", "wake words, announced, spinning"),
        ("yield", "yielding on one CPU (switch floor)"),
    ] {
        let session = format!("ring{kind}{}", std::process::id());
        let (us, options) = ring(kind, &session, rounds, step_us);
        acts_kit::ipc::remove_session_entries(&session);
        rows.push((what, us, options));
    }
    println!(
        "ring of {MEMBERS} processes, {rounds} rounds (a round: one lockstep tick's hand-offs), \
         each member working {step_us} us per round"
    );
    for (what, us, options) in rows {
        let round = us / rounds as f64;
        let beyond = round - (MEMBERS as u64 * step_us) as f64;
        println!(
            "  {what:<34} {round:7.1} us per round, {:6.2} us per hand-off beyond the work  (in force: {options})",
            beyond / MEMBERS as f64
        );
    }
}
