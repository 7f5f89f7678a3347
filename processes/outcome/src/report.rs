//! report.json and report.txt: the contract of design.md ("Reports").

use crate::outcome::Outcome;
use acts_shm_types::{CycleStats, Percentiles};
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// Everything a report is made of.
pub struct ReportInput<'a> {
    /// The session's config (its marks and limits).
    pub cfg: &'a acts_config::Config,
    pub scenario: &'a str,
    pub mode: &'a str,
    pub duration_s: f64,
    pub uavs: usize,
    pub stats: &'a BTreeMap<String, CycleStats>,
    pub machine_floor: Percentiles,
    pub outcome: &'a Outcome,
    pub infeasible_tensions: u64,
    pub samples_seen: &'a BTreeMap<String, u64>,
    pub meta: Value,
    pub ended: &'a str,
    /// The `recording` object (see `recording::summary_json`), or `{"enabled": false}`.
    pub recording: Value,
    /// The `faults` object ([`crate::faults::FaultTally::json`]).
    pub faults: Value,
    /// Wall time per plant tick (us), [`crate::session::SessionTally::tick_wall_us`].
    pub tick_wall_us: Option<f64>,
    /// A split session's link as the vehicle's bridge saw it ([`network`]); null on one
    /// machine.
    pub network: Value,
}

/// Lockstep: the chain's pace against its compute. Each tick runs the four processes one after
/// the other, so their summed compute is its floor; the rest is wake-ups and the monitor. The
/// ratio is taken against the CPU time: with the chain on one CPU a cycle's wall time also
/// counts the successor that preempted it, and unpinned it counts the other CPU's noise. The
/// whole cycles' CPU (step plus waiting and waking) says how much of the tick is CPU work at
/// all: near the tick, the chain's CPU is never idle and the rest is the hops' system calls.
fn lockstep_pace(r: &ReportInput) -> Value {
    let Some(wall) = r.tick_wall_us.filter(|_| r.mode == "lockstep") else {
        return Value::Null;
    };
    let names = acts_shm_types::topology::process_names();
    let stats: Option<Vec<&CycleStats>> = names.iter().map(|n| r.stats.get(*n)).collect();
    let Some(stats) = stats else {
        return Value::Null;
    };
    let sum: f64 = stats.iter().map(|s| s.compute.p50).sum();
    let cpu: f64 = stats.iter().map(|s| s.compute_cpu.p50).sum();
    let cycle: f64 = stats.iter().map(|s| s.cycle_cpu.p50).sum();
    json!({
        "tick_wall_us": wall,
        "compute_sum_p50_us": sum,
        "compute_cpu_sum_p50_us": cpu,
        "cycle_cpu_sum_p50_us": cycle,
        "ratio": if cpu > 0.0 { json!(wall / cpu) } else { Value::Null },
    })
}

fn pct(p: &Percentiles) -> Value {
    json!({ "p50": p.p50, "p99": p.p99, "p999": p.p999, "max": p.max })
}

/// `  (uavs 2 and 3 at 14.6 s)` for an outcome key `k` whose `<k>_pair` names the closest
/// pair (the separation keys), empty for the rest.
fn closest_pair(o: &Value, k: &str) -> String {
    let p = &o[format!("{}_pair", k.trim_end_matches("_m"))];
    for what in ["uavs", "cables"] {
        if let (Some(i), Some(j), Some(t)) = (
            p[what][0].as_u64(),
            p[what][1].as_u64(),
            p["time_s"].as_f64(),
        ) {
            // A UAV sphere in another is a mid-air collision the plant does not simulate.
            let overlap = what == "uavs" && o[k].as_f64().is_some_and(|d| d < 0.0);
            let overlap = if overlap { ", overlapping" } else { "" };
            return format!("  ({what} {i} and {j} at {t:.1} s{overlap})");
        }
    }
    String::new()
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() && x < f64::MAX / 2.0 {
        json!(x)
    } else {
        Value::Null
    }
}

pub fn to_json(r: &ReportInput) -> Value {
    let mut procs = serde_json::Map::new();
    for name in acts_shm_types::topology::process_names() {
        let v = match r.stats.get(name) {
            Some(s) => json!({
                "period_us": s.period_us,
                "deadline_us": s.deadline_us,
                "cycles": s.cycles,
                "deadline_misses": s.deadline_misses,
                "stale_cycles": s.stale_cycles,
                "step_errors": s.step_errors,
                "wake_lateness_us": pct(&s.wake_lateness),
                "compute_us": pct(&s.compute),
                "compute_cpu_us": pct(&s.compute_cpu),
                "cycle_cpu_us": pct(&s.cycle_cpu),
                "input_age_us": pct(&s.input_age),
                "rt_options": acts_kit::rt::describe(s.rt_flags),
                "final": s.final_ != 0,
            }),
            None => Value::Null,
        };
        procs.insert(name.to_string(), v);
    }
    let chain = r
        .stats
        .get("haptic")
        .map(|s| s.chain_latency)
        .unwrap_or_default();
    let o = r.outcome;
    let goal_reached = if o.has_goal() {
        json!(o.time_to_goal_s.is_some())
    } else {
        Value::Null
    };
    let phases: Vec<Value> = o
        .phases
        .iter()
        .map(|p| {
            json!({
                "name": p.name, "start_s": p.start_s, "end_s": p.end_s,
                "max_position_error_m": p.max_position_m,
                "max_orientation_error_deg": p.max_orientation_deg,
                "settled_position_error_m": p.settled_position_m,
                "settled_orientation_error_deg": p.settled_orientation_deg,
                "settle_s": p.settle_s, "observed": p.observed, "recovered": p.recovered,
            })
        })
        .collect();
    // The closest pair of the formation's own parts: (distance, {indices, when}).
    let closest = |c: Option<(crate::geometry::Closest, f64)>, what: &str| match c {
        Some((c, t)) => (
            finite_or_null(c.distance),
            json!({ what: [c.pair.0, c.pair.1], "time_s": t }),
        ),
        None => (Value::Null, Value::Null),
    };
    let uav_sep = closest(o.min_uav_separation, "uavs");
    let cable_dist = closest(o.min_cable_distance, "cables");
    let mut report = json!({
        "scenario": r.scenario,
        "mode": r.mode,
        "duration_s": r.duration_s,
        "uavs": r.uavs,
        "ended": r.ended,
        "processes": procs,
        "chain_latency_us": pct(&chain),
        "chain_latency_samples": chain.count,
        "machine_floor_us": pct(&r.machine_floor),
        "lockstep_pace": lockstep_pace(r),
        "outcome": {
            "goal_reached": goal_reached,
            "time_to_goal_s": o.time_to_goal_s,
            "min_obstacle_distance_m": finite_or_null(o.min_obstacle_distance_m),
            "min_clearance_payload_m": finite_or_null(o.min_clearance_payload_m),
            "min_clearance_cable_m": finite_or_null(o.min_clearance_cable_m),
            "min_clearance_uav_m": finite_or_null(o.min_clearance_uav_m),
            "clearance_per_obstacle": o.per_obstacle.iter().enumerate().map(|(k, (kind, c))| json!({
                "obstacle": k, "shape": kind,
                "payload_m": finite_or_null(c[0]),
                "cable_m": finite_or_null(c[1]),
                "uav_m": finite_or_null(c[2]),
            })).collect::<Vec<_>>(),
            "collisions": o.collisions,
            "collision_ticks": o.collision_ticks,
            "tension_min_n": finite_or_null(o.tension_min_n),
            "tension_max_n": finite_or_null(o.tension_max_n),
            "max_orientation_error_deg": o.max_orientation_error_deg,
            "max_position_error_m": o.max_position_error_m,
            "payload_rms_tracking_error_m": o.rms_tracking_error_m(),
            "dib_active_s": o.dib_active_s(),
            "dib_intervals_s": o.dib_intervals,
            "max_feedback_force_n": o.max_feedback_force_n,
            "tank_injected_j": o.tank_injected_j,
            "tank_bound_j": o.tank_bound_j,
            "tank_excess_j": o.tank_excess_j,
            "feedback_along_push_during_dib_n": o.feedback_along_push_n(),
            "operator_shrink_s": o.shrink_s,
            "operator_open_s": o.open_s,
            "operator_shrink_start_s": o.shrink_start_s,
            "operator_open_start_s": o.open_start_s,
            "infeasible_tension_distributions": r.infeasible_tensions,
            "disturbances": phases,
            "ticks_evaluated": o.tracked,
        },
        "samples_seen": r.samples_seen,
        "meta": r.meta,
        "recording": r.recording,
        "faults": r.faults,
    });
    // Beside the literal above, which is at the json! macro's recursion limit.
    let out = &mut report["outcome"];
    (out["min_uav_separation_m"], out["min_uav_separation_pair"]) = uav_sep;
    (out["min_cable_distance_m"], out["min_cable_distance_pair"]) = cable_dist;
    if !r.network.is_null() {
        report["network"] = r.network.clone();
    }
    let l = &r.cfg.link;
    if !l.is_clean() {
        // On one machine the haptic process emulates it; split, each bridge injects it.
        let by = if r.network.is_null() {
            "emulated"
        } else {
            "bridges"
        };
        report["link"] = json!({
            "delay_ms": l.delay_ms, "jitter_ms": l.jitter_ms, "loss": l.loss, "by": by,
        });
    }
    let marks = crate::marks::judge(r.cfg, &report["outcome"], o.last_time_s);
    report["outcome"]["marks"] = marks.iter().map(|m| m.to_json()).collect();
    report["outcome"]["verdict"] = json!(crate::marks::verdict(&marks));
    report
}

fn f(x: &Value) -> String {
    match x {
        Value::Number(n) => {
            let v = n.as_f64().unwrap_or(0.0);
            if v.fract() == 0.0 && v.abs() < 1e12 {
                format!("{v:.0}")
            } else if v.abs() < 1.0 {
                // Small errors (m, deg) need more than 3 decimals to be read at all.
                format!("{v:.5}")
            } else {
                format!("{v:.3}")
            }
        }
        Value::Null => "-".into(),
        Value::Bool(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// The launcher's restarts as a table (nothing when there were none).
/// The bridge's `network-vehicle.json` in the session directory `dir`, if the session was
/// split across machines (null otherwise).
pub fn network(dir: &std::path::Path) -> Value {
    std::fs::read_to_string(dir.join("network-vehicle.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null)
}

/// The report's `network` section as text.
fn network_text(n: &Value) -> String {
    let f = |v: &Value| v.as_f64().map_or("-".into(), |x| format!("{x:.2}"));
    let r = &n["rtt_ms"];
    let silences = n["silences_ms"].as_array().map_or(&[][..], Vec::as_slice);
    let longest = silences
        .iter()
        .filter_map(Value::as_f64)
        .fold(0.0, f64::max);
    format!(
        "network (vehicle side)  received {}  lost {}  reordered {}  injected loss {}\n  \
         round trip (ms) p50 {} p99 {} p99.9 {} max {}\n  silences over {} ms: {} (longest \
         {longest:.0} ms)\n\n",
        n["received"],
        n["lost"],
        n["reordered"],
        n["injected_lost"],
        f(&r["p50"]),
        f(&r["p99"]),
        f(&r["p999"]),
        f(&r["max"]),
        n["silence_limit_ms"],
        silences.len(),
    )
}

fn restarts_text(faults: &Value) -> String {
    let mut s = String::new();
    let listed = faults["restarts"].as_array().map_or(&[][..], Vec::as_slice);
    if !listed.is_empty() {
        s.push_str("restarts         cause     at (s)  downtime (ms)  #   detail\n");
        for r in listed {
            let num = |k: &str| r[k].as_f64().map_or("-".to_string(), |v| format!("{v:.3}"));
            s.push_str(&format!(
                "{:<16} {:<8} {:>7}  {:>13}  {:<3} {}\n",
                r["process"].as_str().unwrap_or("?"),
                r["cause"].as_str().unwrap_or("?"),
                num("at_s"),
                r["downtime_ms"]
                    .as_f64()
                    .map_or("-".to_string(), |v| format!("{v:.1}")),
                f(&r["count"]),
                r["detail"].as_str().unwrap_or("")
            ));
        }
    }
    let counts: Vec<String> = faults["restart_counts"]
        .as_object()
        .into_iter()
        .flatten()
        .filter(|(_, n)| n.as_u64().is_some_and(|n| n > 0))
        .map(|(p, n)| format!("{p} {n}"))
        .collect();
    let total: u64 = faults["restart_counts"]
        .as_object()
        .into_iter()
        .flatten()
        .filter_map(|(_, n)| n.as_u64())
        .sum();
    if total > listed.len() as u64 {
        s.push_str(&format!(
            "  ... {} more restarts not listed\n",
            total - listed.len() as u64
        ));
    }
    if !counts.is_empty() {
        s.push_str(&format!("  restarts per process: {}\n", counts.join(", ")));
    }
    if let Some(n) = faults["restart_lines_skipped"].as_u64()
        && n > 0
    {
        s.push_str(&format!(
            "  {n} malformed lines of the launcher's restart log skipped\n"
        ));
    }
    if !s.is_empty() {
        s.push('\n');
    }
    s
}

/// The same figures for a person.
pub fn to_text(j: &Value) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "acts session: scenario {}, mode {}, {} s, {} UAVs, ended: {}\n",
        f(&j["scenario"]).trim_matches('"'),
        f(&j["mode"]).trim_matches('"'),
        f(&j["duration_s"]),
        f(&j["uavs"]),
        f(&j["ended"]).trim_matches('"')
    ));
    let m = &j["meta"];
    if m.is_object() {
        s.push_str(&format!(
            "config {} (hash {}), seed {}, git {}, host {}\n",
            f(&m["config"]).trim_matches('"'),
            f(&m["config_hash"]).trim_matches('"'),
            f(&m["seed"]),
            f(&m["git_revision"]).trim_matches('"'),
            f(&m["host"]).trim_matches('"'),
        ));
    }
    let rec = &j["recording"];
    if rec["enabled"] == true {
        s.push_str(&format!(
            "recording {}: {} messages{}{}\n",
            f(&rec["file"]).trim_matches('"'),
            f(&rec["messages"]),
            if rec["complete"] == true {
                ""
            } else {
                " (incomplete)"
            },
            rec["error"]
                .as_str()
                .map(|e| format!(", {e}"))
                .unwrap_or_default()
        ));
    }
    s.push_str(&lost_text(&j["samples_seen"]));
    s.push('\n');
    s.push_str("timing (us)       cycles  misses    held  lateness p50/p99/p99.9/max     compute p50/p99/max    input age p50/p99\n");
    let row = |name: &str, p: &Value| -> String {
        if p.is_null() {
            return format!("{name:<16} (no statistics received)\n");
        }
        let l = &p["wake_lateness_us"];
        let c = &p["compute_us"];
        let a = &p["input_age_us"];
        format!(
            "{name:<16} {:>7} {:>7} {:>7}  {:>7} {:>7} {:>7} {:>8}   {:>6} {:>6} {:>7}   {:>7} {:>7}\n",
            f(&p["cycles"]),
            f(&p["deadline_misses"]),
            f(&p["stale_cycles"]),
            f(&l["p50"]),
            f(&l["p99"]),
            f(&l["p999"]),
            f(&l["max"]),
            f(&c["p50"]),
            f(&c["p99"]),
            f(&c["max"]),
            f(&a["p50"]),
            f(&a["p99"])
        )
    };
    for name in acts_shm_types::topology::process_names() {
        s.push_str(&row(name, &j["processes"][name]));
    }
    let mf = &j["machine_floor_us"];
    s.push_str(&format!(
        "{:<16} {:>7} {:>7} {:>7}  {:>7} {:>7} {:>7} {:>8}   (bare 1 kHz timer, same session)\n",
        "machine floor",
        "",
        "",
        "",
        f(&mf["p50"]),
        f(&mf["p99"]),
        f(&mf["p999"]),
        f(&mf["max"])
    ));
    let cl = &j["chain_latency_us"];
    s.push_str(&format!(
        "chain latency (operator command -> plant state at the haptic loop): p50 {} p99 {} p99.9 {} max {} us\n",
        f(&cl["p50"]),
        f(&cl["p99"]),
        f(&cl["p999"]),
        f(&cl["max"])
    ));
    let lp = &j["lockstep_pace"];
    if !lp.is_null() {
        s.push_str(&format!(
            "lockstep pace: {} us of wall time per tick against {} us of summed compute CPU time p50 ({}x); whole cycles {} us of CPU\n",
            f(&lp["tick_wall_us"]),
            f(&lp["compute_cpu_sum_p50_us"]),
            f(&lp["ratio"]),
            f(&lp["cycle_cpu_sum_p50_us"])
        ));
    }
    s.push('\n');
    if let Some(eps) = j["faults"]["episodes"].as_array()
        && !eps.is_empty()
    {
        s.push_str("faults           kind     from (s)  duration (ms)  detected after (ms)  payload moved (m)  tensions (N)\n");
        for e in eps {
            let num = |k: &str| e[k].as_f64().map_or("-".to_string(), |v| format!("{v:.3}"));
            s.push_str(&format!(
                "{:<16} {:<8} {:>8}  {:>13}  {:>19}  {:>17}  {}-{}{}\n",
                e["process"].as_str().unwrap_or("?"),
                e["kind"].as_str().unwrap_or("?"),
                num("from_s"),
                num("duration_ms"),
                num("detection_latency_ms"),
                num("max_payload_deviation_m"),
                num("tension_min_n"),
                num("tension_max_n"),
                if e["recovered"] == true {
                    ""
                } else {
                    "  (not recovered)"
                }
            ));
        }
        if let Some(n) = j["faults"]["not_listed"].as_u64()
            && n > 0
        {
            s.push_str(&format!("  ... and {n} more episodes\n"));
        }
        s.push('\n');
    }
    s.push_str(&restarts_text(&j["faults"]));
    if let Some(l) = j.get("link").filter(|l| l.is_object()) {
        s.push_str(&format!(
            "link: {} ms +- {} ms each way, loss {} ({})\n",
            f(&l["delay_ms"]),
            f(&l["jitter_ms"]),
            f(&l["loss"]),
            match l["by"].as_str() {
                Some("emulated") => "emulated by the haptic process",
                _ => "injected by the bridges",
            }
        ));
    }
    if let Some(n) = j.get("network").filter(|n| n.is_object()) {
        s.push_str(&network_text(n));
    }
    let o = &j["outcome"];
    s.push_str("outcome\n");
    for (k, label) in [
        (
            "payload_rms_tracking_error_m",
            "payload RMS tracking error (m)",
        ),
        ("max_position_error_m", "max position error (m)"),
        ("max_orientation_error_deg", "max orientation error (deg)"),
        ("tension_min_n", "tension min (N)"),
        ("tension_max_n", "tension max (N)"),
        (
            "infeasible_tension_distributions",
            "infeasible tension distributions",
        ),
        ("collisions", "collisions"),
        ("min_obstacle_distance_m", "min obstacle distance (m)"),
        ("min_uav_separation_m", "min UAV separation (m)"),
        ("min_cable_distance_m", "min cable distance (m)"),
        ("goal_reached", "goal reached"),
        ("time_to_goal_s", "time to goal (s)"),
        ("dib_active_s", "DIB active (s)"),
        ("max_feedback_force_n", "max feedback force (N)"),
        ("tank_injected_j", "energy into the device (J)"),
        ("tank_bound_j", "its passivity bound (J)"),
    ] {
        s.push_str(&format!(
            "  {label:<36} {}{}\n",
            f(&o[k]),
            closest_pair(o, k)
        ));
    }
    if let Some(per) = o["clearance_per_obstacle"].as_array()
        && !per.is_empty()
    {
        s.push_str("\nclearance per obstacle (m)   payload   cables     UAVs\n");
        for c in per {
            s.push_str(&format!(
                "  [{}] {:<22} {:>7}  {:>7}  {:>7}\n",
                f(&c["obstacle"]),
                c["shape"].as_str().unwrap_or("?"),
                f(&c["payload_m"]),
                f(&c["cable_m"]),
                f(&c["uav_m"])
            ));
        }
    }
    if let Some(marks) = o["marks"].as_array()
        && !marks.is_empty()
    {
        s.push_str("\nmarks\n");
        for m in marks {
            s.push_str(&format!(
                "  {:<4} {:<30} {:<34} {}\n",
                if m["pass"] == true { "ok" } else { "MISS" },
                m["name"].as_str().unwrap_or(""),
                m["value"].as_str().unwrap_or(""),
                m["limit"].as_str().unwrap_or("")
            ));
        }
        s.push_str(&format!(
            "  verdict: {}\n",
            o["verdict"].as_str().unwrap_or("none")
        ));
    }
    if let Some(ph) = o["disturbances"].as_array()
        && !ph.is_empty()
    {
        s.push_str("\ndisturbance  max dev (m / deg)   after settle window (m / deg)  settle (s)  recovered\n");
        for p in ph {
            s.push_str(&format!(
                "  {:<10} {:>7} / {:<7}     {:>7} / {:<7}            {:>6}     {}\n",
                f(&p["name"]).trim_matches('"'),
                f(&p["max_position_error_m"]),
                f(&p["max_orientation_error_deg"]),
                f(&p["settled_position_error_m"]),
                f(&p["settled_orientation_error_deg"]),
                f(&p["settle_s"]),
                f(&p["recovered"])
            ));
        }
    }
    s
}

/// The streams the monitor saw gaps in (`<stream>_lost` > 0), one line; empty when none.
fn lost_text(seen: &Value) -> String {
    let lost: Vec<String> = seen
        .as_object()
        .into_iter()
        .flatten()
        .filter_map(|(k, v)| {
            let stream = k.strip_suffix("_lost")?;
            let n = v.as_u64().filter(|n| *n > 0)?;
            Some(format!("{stream} {n}"))
        })
        .collect();
    if lost.is_empty() {
        return String::new();
    }
    format!(
        "samples the monitor missed (gaps in their sequence, missing from the recording): {}\n",
        lost.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::restarts::{Cause, Restart, Restarts};

    #[test]
    fn restarts_are_a_table_with_their_counts() {
        let line = |p: &str, cause, count| {
            Restart {
                process: p.into(),
                cause,
                detail: "no cycle for 21 ms".into(),
                count,
                at_s: Some(2.5),
                at_ns: 7,
            }
            .to_line()
        };
        let log =
            line("generator", Cause::Stalled, 1) + &line("generator", Cause::Died, 2) + "garbage\n";
        let r = Restarts::parse(&log);
        let (listed, counts, skipped) = r.json(|_, at| (at == 7).then_some(63.5));
        let faults = json!({"restarts": listed, "restart_counts": counts,
            "restart_lines_skipped": skipped});
        let t = restarts_text(&faults);
        let rows: Vec<&str> = t.lines().collect();
        assert!(rows[0].starts_with("restarts"), "{t}");
        assert!(rows[1].starts_with("generator") && rows[1].contains("stalled"));
        assert!(rows[1].contains("2.500") && rows[1].contains("63.5"), "{t}");
        assert!(rows[1].ends_with("no cycle for 21 ms"), "{t}");
        assert!(rows[2].contains("died"));
        assert!(t.contains("restarts per process: generator 2"), "{t}");
        assert!(t.contains("1 malformed lines"), "{t}");
        // No restarts, no section.
        let (l, c, k) = Restarts::default().json(|_, _| None);
        let none = json!({"restarts": l, "restart_counts": c, "restart_lines_skipped": k});
        assert_eq!(restarts_text(&none), "");
    }

    #[test]
    fn samples_the_monitor_missed_are_named_per_stream() {
        let seen = json!({"actuation": 11984, "actuation_lost": 16, "plant_state": 12001,
            "plant_state_lost": 0, "reference_lost": 2});
        let t = lost_text(&seen);
        assert!(t.ends_with(": actuation 16, reference 2\n"), "{t}");
        assert!(!t.contains("plant_state"), "{t}");
        assert_eq!(lost_text(&json!({"actuation": 5, "actuation_lost": 0})), "");
    }
}
