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
//!   cargo bench -p acts-kit --bench ring [-- --rounds N]    (default 20,000)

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
fn member(session: &str, me: usize, rounds: u64) {
    let rt = acts_kit::rt::pin_for_lockstep(true, None);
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
        out.publish(Header::default(), |x| x.count = 8)
            .unwrap_or_else(|e| fail(&format!("member {me}: publish: {e}")));
    }
    if me == 0 {
        next(&mut seen);
        let options = acts_kit::rt::describe(rt.flags);
        println!("{} {}", t0.elapsed().as_secs_f64() * 1e6, options.join(","));
    }
}

/// A member of the bare ring: the kit's wake words alone (`acts_kit::wake`), no sample.
fn futex_member(session: &str, me: usize, rounds: u64) {
    let rt = acts_kit::rt::pin_for_lockstep(true, None);
    let page = acts_kit::wake::WakePage::open(session)
        .unwrap_or_else(|e| fail(&format!("member {me}: {e}")));
    // The four names hash to four words (a shared word would merge two counters).
    let (mine, next) = (page.word(&service(me)), page.word(&service(me + 1)));
    // A new session's page is zero; each member counts the wakes of its own word.
    let mut seen = 0u32;
    let wait = |seen: &mut u32| {
        while mine.arm() == *seen {
            mine.wait(*seen, Duration::from_millis(50))
                .unwrap_or_else(|e| fail(&format!("member {me}: futex wait: {e}")));
        }
        *seen = seen.wrapping_add(1);
    };
    let t0 = Instant::now();
    for round in 0..rounds {
        if me != 0 || round > 0 {
            wait(&mut seen);
        }
        next.wake();
    }
    if me == 0 {
        wait(&mut seen);
        let options = acts_kit::rt::describe(rt.flags);
        println!("{} {}", t0.elapsed().as_secs_f64() * 1e6, options.join(","));
    }
}

/// Runs the ring of `kind` ("kit" or "futex") with four child processes of this binary and
/// returns the wall time of `rounds` rounds (us) and the options in force.
fn ring(kind: &str, session: &str, rounds: u64) -> (f64, String) {
    let exe = std::env::current_exe().unwrap_or_else(|e| fail(&format!("own path: {e}")));
    let children: Vec<_> = (0..MEMBERS)
        .map(|me| {
            Command::new(&exe)
                .env(MEMBER_ENV, format!("{kind}:{session}:{me}"))
                .args(["--rounds", &rounds.to_string()])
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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .map(|s| {
            s.parse::<u64>()
                .ok()
                .filter(|&n| (1..=10_000_000).contains(&n))
                .unwrap_or_else(|| fail(&format!("--rounds {s}: a whole number in 1..=10000000")))
        })
        .unwrap_or(20_000);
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
            "futex" => futex_member(session, me, rounds),
            _ => member(session, me, rounds),
        }
        return;
    }
    let session = format!("ring{}", std::process::id());
    let (kit_us, kit_options) = ring("kit", &session, rounds);
    acts_kit::ipc::remove_session_entries(&session);
    let bare = format!("ringfutex{}", std::process::id());
    let (futex_us, futex_options) = ring("futex", &bare, rounds);
    acts_kit::ipc::remove_session_entries(&bare);
    println!(
        "ring of {MEMBERS} processes, {rounds} rounds (a round: one lockstep tick's hand-offs)"
    );
    for (what, us, options) in [
        ("kit (iceoryx2 sample + wake word)", kit_us, kit_options),
        ("wake words alone (futex)", futex_us, futex_options),
    ] {
        let round = us / rounds as f64;
        println!(
            "  {what:<34} {round:7.1} us per round {:6.2} us per hand-off  (in force: {options})",
            round / MEMBERS as f64
        );
    }
}
