//! The fault campaign's table (`scripts/faults.sh`): one row per injected fault, judged by the
//! campaign's marks.
//!
//! Marks: the session completes; cable tensions stay within [`TENSION_MIN_N`, `TENSION_MAX_N`];
//! no collision; while the victim is silent the payload stays within [`HOLD_M`] of where it
//! was; in realtime a reader notices the silence within [`DETECT_MS`]; and the scenario's own
//! marks still pass (a translation still reaches its goal). The table also shows the launcher's
//! restarts of the session (`faults.restart_counts`, with their causes).

use serde_json::Value;
use std::fmt::Write;
use std::path::Path;

pub const TENSION_MIN_N: f64 = 0.1;
pub const TENSION_MAX_N: f64 = 10.0;
pub const HOLD_M: f64 = 0.05;
pub const DETECT_MS: f64 = 20.0;

/// One injected fault and what its session reported.
#[derive(Debug, Clone, Default)]
pub struct Row {
    /// `victim kind amount`, e.g. `generator stop 0.5` (as the script wrote it).
    pub case: String,
    pub exit_ok: bool,
    pub report: Option<Value>,
    pub realtime: bool,
    /// When the fault struck (s of session time, `dir/at.txt`), if known: the episode judged
    /// is the victim's that began within [`STRIKE_WINDOW_S`] of it, not one a machine-wide
    /// stall caused elsewhere in the session.
    pub at_s: Option<f64>,
}

/// How far from the strike time (s) the fault's episode may begin: the script's clock and
/// the session's differ by the launch and the detection.
pub const STRIKE_WINDOW_S: f64 = 1.0;

fn f(v: &Value) -> Option<f64> {
    v.as_f64()
}

impl Row {
    /// Reads `dir/case.txt`, `dir/exit` and `dir/report.json`.
    pub fn from_dir(dir: &Path) -> Self {
        let read = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
        let report: Option<Value> = serde_json::from_str(&read("report.json")).ok();
        let realtime = report.as_ref().is_some_and(|r| r["mode"] == "realtime");
        Self {
            case: read("case.txt").trim().to_string(),
            exit_ok: read("exit").trim() == "0",
            report,
            realtime,
            at_s: read("at.txt").trim().parse().ok(),
        }
    }

    fn victim(&self) -> &str {
        self.case.split_whitespace().next().unwrap_or("")
    }

    /// The victim corrupted its samples (`victim nan` / `victim garbage`) instead of going
    /// silent: its readers hold.
    fn injected(&self) -> bool {
        matches!(self.case.split_whitespace().nth(1), Some("nan" | "garbage"))
    }

    /// The longest degraded episode the fault caused (the injected one; scheduling can add
    /// short ones), if the report lists any: a silence of the victim's output, or for an
    /// injection a reader's hold; near the strike time where it is known.
    fn silence(&self) -> Option<&Value> {
        let injected = self.injected();
        let near = |e: &Value| match (self.at_s, f(&e["from_s"])) {
            (Some(at), Some(from)) => (from - at).abs() <= STRIKE_WINDOW_S,
            _ => true,
        };
        self.report.as_ref()?["faults"]["episodes"]
            .as_array()?
            .iter()
            .filter(|e| {
                let ours = if injected {
                    e["kind"] == "held" && e["process"] != self.victim()
                } else {
                    e["kind"] == "silent" && e["process"] == self.victim()
                };
                ours && near(e)
            })
            .max_by(|a, b| {
                let d = |e: &Value| f(&e["duration_ms"]).unwrap_or(0.0);
                d(a).total_cmp(&d(b))
            })
    }

    /// The launcher's restarts in this session: how many, and their causes
    /// (`1 stalled`, `2 died`), `0` without any, `-` without a report.
    pub fn restarts(&self) -> String {
        let Some(r) = &self.report else {
            return "-".into();
        };
        let listed = r["faults"]["restarts"]
            .as_array()
            .map_or(&[][..], Vec::as_slice);
        let total: u64 = r["faults"]["restart_counts"]
            .as_object()
            .into_iter()
            .flatten()
            .filter_map(|(_, n)| n.as_u64())
            .sum();
        if total == 0 {
            return "0".into();
        }
        let mut causes: Vec<&str> = Vec::new();
        for c in listed.iter().filter_map(|e| e["cause"].as_str()) {
            if !causes.contains(&c) {
                causes.push(c);
            }
        }
        format!("{total} {}", causes.join("+"))
    }

    /// The marks this row missed (empty: pass).
    pub fn missed(&self) -> Vec<String> {
        let mut m = Vec::new();
        let Some(r) = &self.report else {
            return vec!["no report".into()];
        };
        if !self.exit_ok || r["ended"] != "completed" {
            m.push(format!(
                "session {} (exit {})",
                r["ended"],
                if self.exit_ok { "0" } else { "non-zero" }
            ));
        }
        let o = &r["outcome"];
        match (f(&o["tension_min_n"]), f(&o["tension_max_n"])) {
            (Some(lo), Some(hi)) if lo >= TENSION_MIN_N && hi <= TENSION_MAX_N => {}
            (lo, hi) => m.push(format!("tensions {lo:?}..{hi:?} N")),
        }
        if o["collisions"].as_u64().unwrap_or(0) > 0 {
            m.push("collision".into());
        }
        if o["verdict"] == "fail" {
            m.push("the scenario's own marks".into());
        }
        if let Some(e) = self.silence() {
            if f(&e["max_payload_deviation_m"]).is_none_or(|d| d >= HOLD_M) {
                m.push(format!(
                    "payload moved {} m while degraded",
                    e["max_payload_deviation_m"]
                ));
            }
            // A refused sample is noticed by the reader that refuses it, in that cycle.
            if self.realtime
                && !self.injected()
                && f(&e["detection_latency_ms"]).is_none_or(|d| d > DETECT_MS)
            {
                m.push(format!("detected after {} ms", e["detection_latency_ms"]));
            }
        }
        m
    }
}

/// The campaign's table and, below it, every missed mark.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<26} {:<10} {:>11} {:>12} {:>10} {:>13}  {:<12} verdict",
        "fault", "ended", "silent (ms)", "detect (ms)", "moved (m)", "tensions (N)", "restarts"
    );
    let num = |v: Option<&Value>, k: &str, p: usize| {
        v.and_then(|e| f(&e[k]))
            .map_or("-".to_string(), |x| format!("{x:.p$}"))
    };
    for r in rows {
        let e = r.silence();
        let o = r.report.as_ref().map(|r| &r["outcome"]);
        let ended = r.report.as_ref().map_or("-".to_string(), |r| {
            r["ended"].as_str().unwrap_or("?").to_string()
        });
        let tensions = match o.map(|o| (f(&o["tension_min_n"]), f(&o["tension_max_n"]))) {
            Some((Some(a), Some(b))) => format!("{a:.2}-{b:.2}"),
            _ => "-".into(),
        };
        let verdict = if r.missed().is_empty() {
            "pass"
        } else {
            "MISSED"
        };
        let _ = writeln!(
            s,
            "{:<26} {:<10} {:>11} {:>12} {:>10} {:>13}  {:<12} {verdict}",
            r.case,
            ended,
            num(e, "duration_ms", 0),
            num(e, "detection_latency_ms", 1),
            num(e, "max_payload_deviation_m", 3),
            tensions,
            r.restarts()
        );
    }
    for r in rows {
        for m in r.missed() {
            let _ = writeln!(s, "  {}: {m}", r.case);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn row(ended: &str, moved: f64, detect: f64, t: (f64, f64)) -> Row {
        Row {
            case: "controller stop 0.5".into(),
            exit_ok: true,
            realtime: true,
            at_s: None,
            report: Some(json!({
                "mode": "realtime",
                "ended": ended,
                "outcome": {"tension_min_n": t.0, "tension_max_n": t.1, "collisions": 0},
                "faults": {"episodes": [
                    {"kind": "held", "process": "plant", "max_payload_deviation_m": 1.0},
                    {"kind": "silent", "process": "controller", "duration_ms": 500.0,
                     "detection_latency_ms": detect, "max_payload_deviation_m": moved}
                ]}
            })),
        }
    }

    #[test]
    fn a_held_payload_passes() {
        let r = row("completed", 0.014, 11.0, (2.6, 3.5));
        assert!(r.missed().is_empty(), "{:?}", r.missed());
        assert!(table(&[r]).contains("pass"));
    }

    #[test]
    fn the_table_shows_the_restarts() {
        let quiet = row("completed", 0.014, 11.0, (2.6, 3.5));
        assert_eq!(quiet.restarts(), "0");
        let mut r = quiet.clone();
        r.report.as_mut().unwrap()["faults"]["restarts"] = json!([
            {"process": "controller", "cause": "stalled"},
            {"process": "controller", "cause": "died"}
        ]);
        r.report.as_mut().unwrap()["faults"]["restart_counts"] =
            json!({"haptic": 0, "controller": 2});
        assert_eq!(r.restarts(), "2 stalled+died");
        let t = table(&[quiet, r]);
        let lines: Vec<&str> = t.lines().collect();
        assert!(lines[0].contains("restarts"), "{t}");
        assert!(
            lines[2].contains("2 stalled+died") && lines[2].ends_with("pass"),
            "{t}"
        );
        assert_eq!(Row::default().restarts(), "-");
    }

    #[test]
    fn each_mark_is_judged() {
        assert_eq!(row("completed", 0.2, 11.0, (2.6, 3.5)).missed().len(), 1);
        assert_eq!(row("completed", 0.01, 25.0, (2.6, 3.5)).missed().len(), 1);
        assert_eq!(row("completed", 0.01, 11.0, (0.0, 28.0)).missed().len(), 1);
        assert_eq!(row("interrupted", 0.01, 11.0, (2.6, 3.5)).missed().len(), 1);
        let mut failed = row("completed", 0.01, 11.0, (2.6, 3.5));
        failed.report.as_mut().unwrap()["outcome"]["verdict"] = "fail".into();
        assert_eq!(failed.missed(), ["the scenario's own marks"]);
        let none = Row {
            case: "x".into(),
            ..Default::default()
        };
        assert_eq!(none.missed(), ["no report"]);
    }

    #[test]
    fn an_injection_is_judged_by_its_readers_hold() {
        // `controller nan`: the plant's hold (1.0 m in `row`) is what counts, with no
        // detection mark; the controller's silence is not this fault.
        let mut r = row("completed", 0.01, 25.0, (2.6, 3.5));
        r.case = "controller nan".into();
        assert_eq!(r.missed(), ["payload moved 1.0 m while degraded"]);
        r.report.as_mut().unwrap()["faults"]["episodes"][0]["max_payload_deviation_m"] =
            0.002.into();
        assert!(r.missed().is_empty(), "{:?}", r.missed());
    }

    #[test]
    fn the_episode_judged_is_the_one_at_the_strike() {
        // The fault at 61.7 s was detected in 10 ms; a machine-wide stall at 50.5 s silenced
        // the victim longer and was noticed late. Only the strike's episode is the fault's.
        let mut r = row("completed", 0.001, 10.4, (1.2, 3.8));
        let stall = json!({"kind": "silent", "process": "controller", "duration_ms": 900.0,
            "detection_latency_ms": 32.7, "max_payload_deviation_m": 0.0, "from_s": 50.5});
        let eps = &mut r.report.as_mut().unwrap()["faults"]["episodes"];
        eps[1]["from_s"] = 61.5.into();
        eps.as_array_mut().unwrap().push(stall);
        assert_eq!(r.missed(), ["detected after 32.7 ms"]);
        r.at_s = Some(61.7);
        assert!(r.missed().is_empty(), "{:?}", r.missed());
    }
}
