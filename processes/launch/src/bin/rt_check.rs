//! acts-rt-check: what this machine permits of the real-time options, and the floor a timed
//! loop can reach here (a bare 1 kHz timer). Normally run through `scripts/rt-check.sh`.

use acts_config::{Config, Realtime};
use acts_kit::rt;
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "rt-check",
    version,
    about = "Check the real-time set-up: preemption model, permitted options, bare-timer floor, \
             the periodic interrupt of each CPU"
)]
struct Args {
    /// Seconds of the bare-timer floor (1 kHz).
    #[arg(long, default_value_t = 10)]
    seconds: u64,
    /// Take the `[realtime]` options from this config (default: acts's defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also measure the floor with every option off (default scheduling), for comparison.
    #[arg(long)]
    compare: bool,
}

fn verdict<T>(r: &Result<T, String>, ok: impl Fn(&T) -> String) -> String {
    match r {
        Ok(v) => format!("permitted{}", ok(v)),
        Err(e) => format!("NOT permitted: {e}"),
    }
}

fn floor_line(label: &str, rt_opts: &Realtime, cycles: u64) {
    let (h, flags) = rt::timer_floor(rt_opts, cycles);
    let p = h.percentiles_us();
    let inforce = rt::describe(flags);
    println!(
        "  {label:<22} p50 {:>7.1}  p99 {:>7.1}  p99.9 {:>8.1}  max {:>9.1}  ({} wakes; in force: {})",
        p.p50,
        p.p99,
        p.p999,
        p.max,
        p.count,
        if inforce.is_empty() {
            "none".to_string()
        } else {
            inforce.join(", ")
        }
    );
}

/// Seconds a thread spins on each CPU to find the scheduler tick.
const TICK_SECONDS: f64 = 2.0;
/// Shortest gap between two clock reads that counts as time taken from the spinning thread.
const MIN_GAP_NS: u64 = 2_000;

/// Where the periodic interrupt of each CPU falls in the millisecond (`acts_kit::ticks`).
fn tick_lines() {
    const MS: u64 = 1_000_000;
    println!(
        "periodic interrupt of each CPU, as a thread spinning {TICK_SECONDS} s on it sees it \
         (phase in the millisecond of CLOCK_MONOTONIC):"
    );
    let mut turn: Option<f64> = None;
    for cpu in rt::allowed_cpus() {
        let gaps = match acts_kit::ticks::record(cpu, TICK_SECONDS, MIN_GAP_NS, 1 << 18) {
            Ok(g) => g,
            Err(e) => {
                println!("  CPU {cpu:<3} not measured: {e}");
                continue;
            }
        };
        match acts_kit::ticks::find_tick(&gaps, MS) {
            Some(t) => {
                println!(
                    "  CPU {cpu:<3} {:>5.0} a second at {:>5.1} us, {:.1} us each (p50), \
                     drifting {:+.1} us/s",
                    t.per_s, t.phase_us, t.cost_us, t.drift_us_per_s
                );
                if t.drift_us_per_s.abs() > 0.5 {
                    turn = Some(turn.unwrap_or(0.0).max(t.turn_s(MS)));
                }
            }
            None => println!(
                "  CPU {cpu:<3} none found ({} gaps of {} us or more)",
                gaps.len(),
                MIN_GAP_NS / 1000
            ),
        }
    }
    if let Some(turn) = turn {
        println!(
            "A timed loop released just after that phase is late by about that much. The \
             phase drifts once around the millisecond in {turn:.0} s: in a shorter session one \
             loop (the haptic loop, the plant, the machine floor) can meet it and another not, \
             so compare lateness percentiles over sessions of at least that length."
        );
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let opts = match &args.config {
        Some(path) => match Config::load(path) {
            Ok(c) => c.realtime,
            Err(e) => {
                eprintln!("rt-check: {e}");
                return ExitCode::from(2);
            }
        },
        None => Realtime::default(),
    };
    if args.seconds == 0 || args.seconds > 3600 {
        eprintln!("rt-check: --seconds {}: between 1 and 3600", args.seconds);
        return ExitCode::from(2);
    }
    let p = rt::probe();
    println!("real-time set-up of this machine");
    println!("  kernel preemption      {}", p.preemption);
    println!(
        "  SCHED_FIFO             {}",
        verdict(&p.sched_fifo, |max| format!(" (priorities 1..={max})"))
    );
    if let Some((runtime, period)) = p.rt_throttling {
        let what = if runtime < 0 {
            "off".to_string()
        } else {
            format!(
                "{runtime} of every {period} us: a FIFO task that never sleeps stalls {} ms a period",
                (period - runtime) / 1000
            )
        };
        println!("  RT throttling          {what}");
    }
    println!(
        "  mlockall               {}",
        verdict(&p.mlockall, |_| String::new())
    );
    println!(
        "  CPU affinity           {}",
        verdict(&p.affinity, |n| format!(" ({n} CPUs)"))
    );
    println!(
        "  /dev/cpu_dma_latency   {}",
        verdict(&p.cpu_dma_latency, |_| String::new())
    );
    println!("  timer slack            permitted (prctl)");
    println!();
    println!(
        "options a session applies ([realtime]): fifo_priority {}, mlockall {}, cpu {}, \
         timer_slack_ns {}, cpu_dma_latency {}, spin_us {}",
        opts.fifo_priority,
        opts.mlockall,
        opts.cpu,
        opts.timer_slack_ns,
        opts.cpu_dma_latency,
        opts.spin_us
    );
    println!(
        "bare 1 kHz timer, {} s each, lateness after the deadline (us):",
        args.seconds
    );
    let cycles = args.seconds * 1000;
    floor_line("with those options", &opts, cycles);
    if args.compare {
        let off = Realtime {
            fifo_priority: 0,
            mlockall: false,
            cpu: -1,
            timer_slack_ns: 0,
            cpu_dma_latency: false,
            spin_us: 0.0,
            lockstep_pin: false,
            lockstep_cpus: 1,
        };
        floor_line("default scheduling", &off, cycles);
    }
    tick_lines();
    if !p.all_permitted() {
        println!();
        println!(
            "Options that are not permitted are left out at run time (the report lists the ones \
             in force). Run as root, or grant CAP_SYS_NICE and CAP_IPC_LOCK and write access \
             to /dev/cpu_dma_latency."
        );
    }
    ExitCode::SUCCESS
}
