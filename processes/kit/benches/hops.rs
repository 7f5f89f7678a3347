//! Per-hop latency of a realtime session beside a bare hop of the kit's ports, measured in the
//! same run.
//!
//! 1. A realtime hover session (`scripts/launch.sh`, the config's `[realtime]` options): each
//!    service's publish -> reader, from the report. Woken readers (generator,
//!    controller) report it as their wake-up lateness (wake-up minus the trigger's publish
//!    stamp); the timed readers (plant, haptic) read their input at their own tick, so theirs
//!    is the input's age there.
//! 2. The bare hop: this binary publishes a PlantState (the chain's largest sample) and wakes
//!    its word at 1 kHz, and a child process of its own wakes on the word and takes the
//!    sample: publish -> wake-up, with no task around it.
//!
//!   cargo bench -p acts-kit --bench hops [-- --seconds N]    (default 10 s each)

use acts_config::Realtime;
use acts_kit::clock::{PeriodicTimer, now_ns};
use acts_kit::stats::Hist;
use acts_kit::{InputPort, Mode, Session};
use acts_shm_types::{Header, PlantState};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SERVICE: &str = "bench/hop";
const READER_ENV: &str = "ACTS_HOP_READER";

fn fail(what: &str) -> ! {
    eprintln!("hops: {what}");
    std::process::exit(1)
}

/// The child: wakes on every sample's word and records publish -> wake-up; prints
/// `p50 p99 p999 max count` (us) when `n` arrived or the writer went quiet.
fn reader(session: &str, n: u64) {
    let _rt = acts_kit::rt::apply(&Realtime::default(), false);
    let s = Session::open(session, "hop-reader", Mode::Realtime)
        .unwrap_or_else(|e| fail(&format!("reader session: {e}")));
    let input = s
        .subscribe::<PlantState>(SERVICE, 1)
        .unwrap_or_else(|e| fail(&format!("subscribe: {e}")));
    let mut h = Hist::new();
    let mut seen = None;
    // The writer waits for this reader at its ready barrier.
    let mut quiet_since = Instant::now();
    while h.len() < n && quiet_since.elapsed() < Duration::from_secs(5) {
        let _ = input.wait_notified(Duration::from_millis(100));
        let woke = now_ns();
        if input.refresh().unwrap_or(false)
            && let Some(hd) = input.arrival()
            && Some(hd.seq) != seen
        {
            seen = Some(hd.seq);
            h.record_ns(woke.saturating_sub(hd.publish_ns));
            quiet_since = Instant::now();
        }
    }
    let p = h.percentiles_us();
    println!("{} {} {} {} {}", p.p50, p.p99, p.p999, p.max, p.count);
}

/// The bare hop: `n` samples at 1 kHz to a child process.
fn bare_hop(n: u64) -> Vec<f64> {
    let session = format!("hops{}", std::process::id());
    let exe = std::env::current_exe().unwrap_or_else(|e| fail(&format!("own path: {e}")));
    let child = Command::new(exe)
        .env(READER_ENV, &session)
        .arg(n.to_string())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| fail(&format!("reader process: {e}")));
    let done = {
        let _rt = acts_kit::rt::apply(&Realtime::default(), true);
        let s = Session::open(&session, "hop-writer", Mode::Realtime)
            .unwrap_or_else(|e| fail(&format!("writer session: {e}")));
        let mut out = s
            .publish::<PlantState>(SERVICE, 1)
            .unwrap_or_else(|e| fail(&format!("publish: {e}")));
        let shutdown = acts_kit::shutdown::Shutdown::manual();
        acts_kit::ipc::ready_barrier(&[&out], &[], Duration::from_secs(20), &shutdown)
            .unwrap_or_else(|e| fail(&format!("ready barrier: {e}")));
        // Off the kernel tick, as the session's loops.
        let mut timer = PeriodicTimer::aligned(1_000_000, 100_000, 0);
        for _ in 0..n {
            timer.wait();
            out.publish(Header::default(), |x| x.count = 8)
                .unwrap_or_else(|e| fail(&format!("publish: {e}")));
        }
        child
            .wait_with_output()
            .unwrap_or_else(|e| fail(&format!("reader: {e}")))
    };
    // Every port is closed now: what is left of the session can go.
    acts_kit::ipc::remove_session_entries(&session);
    String::from_utf8_lossy(&done.stdout)
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect()
}

fn session_hops(root: &Path, seconds: u64) -> Value {
    let out = root.join("target/bench-hops/session");
    let status = Command::new(root.join("scripts/launch.sh"))
        .current_dir(root)
        .args([
            "--config",
            "config/hover.toml",
            "--mode",
            "realtime",
            "--quiet",
        ])
        .args(["--duration", &seconds.to_string()])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .status()
        .unwrap_or_else(|e| fail(&format!("scripts/launch.sh: {e}")));
    if !status.success() {
        fail(&format!(
            "the session failed ({status}); see {}",
            out.display()
        ));
    }
    let text = std::fs::read_to_string(out.join("report.json"))
        .unwrap_or_else(|e| fail(&format!("report.json: {e}")));
    serde_json::from_str(&text).unwrap_or_else(|e| fail(&format!("report.json: {e}")))
}

fn row(label: &str, p: &Value) {
    let f = |k: &str| p[k].as_f64().map_or("-".into(), |v| format!("{v:.1}"));
    println!(
        "{label:<52} {:>8} {:>8} {:>8} {:>9}",
        f("p50"),
        f("p99"),
        f("p999"),
        f("max")
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Ok(session) = std::env::var(READER_ENV) {
        let n = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10_000);
        reader(&session, n);
        return;
    }
    // `cargo bench` passes `--bench`; ours is `--seconds N`.
    let seconds = args
        .iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .map(|s| {
            s.parse::<u64>()
                .ok()
                .filter(|&n| (1..=3600).contains(&n))
                .unwrap_or_else(|| fail(&format!("--seconds {s}: a whole number in 1..=3600")))
        })
        .unwrap_or(10);
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    eprintln!("hops: realtime hover for {seconds} s, then the bare hop for {seconds} s");
    let r = session_hops(&root, seconds);
    let bare = bare_hop(seconds * 1000);
    let p = &r["processes"];
    println!(
        "{:<52} {:>8} {:>8} {:>8} {:>9}",
        "hop: publish -> reader (us)", "p50", "p99", "p99.9", "max"
    );
    row(
        "haptic_command -> generator (woken)",
        &p["generator"]["wake_lateness_us"],
    );
    row(
        "reference -> controller (woken)",
        &p["controller"]["wake_lateness_us"],
    );
    row(
        "actuation -> plant (age at its tick)",
        &p["plant"]["input_age_us"],
    );
    row(
        "plant_state -> haptic (age at its tick)",
        &p["haptic"]["input_age_us"],
    );
    row(
        "chain: command -> state at the haptic loop",
        &r["chain_latency_us"],
    );
    let bare = match bare.as_slice() {
        [p50, p99, p999, max, _] => {
            serde_json::json!({"p50": p50, "p99": p99, "p999": p999, "max": max})
        }
        _ => fail("the bare hop's reader printed nothing"),
    };
    row("bare hop (PlantState, sample + wake word, 1 kHz)", &bare);
    let opts = p["generator"]["rt_options"].clone();
    println!("real-time options in force (generator): {opts}");
}
