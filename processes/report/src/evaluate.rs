//! The evaluation table of `scripts/evaluate.sh`: one row per scenario from its report.json.
//!
//! Columns: scenario | goal reached | time | min clearance (cables/UAVs) | tension range |
//! max orientation error | DIB-active time | verdict. The verdict is the monitor's
//! (`outcome.verdict`, from the scenario's `[marks]`); a report that cannot be read fails.

use serde_json::Value;
use std::path::Path;

/// One scenario's figures, as printed.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub scenario: String,
    pub goal: String,
    pub time: String,
    pub clearance: String,
    pub tensions: String,
    pub orientation: String,
    pub dib: String,
    pub verdict: String,
    /// The marks it missed (`name: value (limit)`), or why there is no report.
    pub missed: Vec<String>,
}

impl Row {
    pub fn passed(&self) -> bool {
        self.verdict == "pass"
    }

    /// A scenario whose session produced no readable report.
    pub fn broken(scenario: &str, why: &str) -> Self {
        let dash = || "-".to_string();
        Self {
            scenario: scenario.into(),
            goal: dash(),
            time: dash(),
            clearance: dash(),
            tensions: dash(),
            orientation: dash(),
            dib: dash(),
            verdict: "error".into(),
            missed: vec![why.into()],
        }
    }

    pub fn from_report(r: &Value) -> Self {
        let o = &r["outcome"];
        let n = |k: &str| o[k].as_f64();
        let fmt = |x: Option<f64>, p: usize| x.map_or("-".into(), |v| format!("{v:.p$}"));
        let clearance = [n("min_clearance_cable_m"), n("min_clearance_uav_m")]
            .into_iter()
            .flatten()
            .reduce(f64::min);
        let missed = o["marks"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter(|m| m["pass"] != true)
                    .map(|m| {
                        format!(
                            "{}: {} ({})",
                            m["name"].as_str().unwrap_or("?"),
                            m["value"].as_str().unwrap_or("?"),
                            m["limit"].as_str().unwrap_or("?")
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        Self {
            scenario: r["scenario"].as_str().unwrap_or("?").into(),
            goal: match o["goal_reached"].as_bool() {
                Some(true) => "yes".into(),
                Some(false) => "no".into(),
                None => "-".into(),
            },
            time: fmt(n("time_to_goal_s"), 1),
            clearance: fmt(clearance, 3),
            tensions: match (n("tension_min_n"), n("tension_max_n")) {
                (Some(a), Some(b)) => format!("{a:.2}-{b:.2} N"),
                _ => "-".into(),
            },
            orientation: fmt(n("max_orientation_error_deg"), 3),
            dib: fmt(n("dib_active_s"), 2),
            verdict: o["verdict"].as_str().unwrap_or("none").into(),
            missed,
        }
    }

    /// Reads DIR/report.json, or the .json file given; the directory names the scenario if
    /// the report cannot be read.
    pub fn from_path(path: &Path) -> Self {
        let is_file = path.extension().is_some_and(|e| e == "json");
        let file = if is_file {
            path.to_path_buf()
        } else {
            path.join("report.json")
        };
        let dir = if is_file { path.parent() } else { Some(path) };
        let name = dir
            .and_then(Path::file_name)
            .map_or("?".into(), |n| n.to_string_lossy().into_owned());
        match std::fs::read_to_string(&file) {
            Err(e) => Self::broken(&name, &format!("{}: {e}", file.display())),
            Ok(text) => match serde_json::from_str::<Value>(&text) {
                Err(e) => Self::broken(&name, &format!("{}: {e}", file.display())),
                Ok(v) => Self::from_report(&v),
            },
        }
    }
}

const HEAD: [&str; 8] = [
    "scenario",
    "goal reached",
    "time (s)",
    "min clearance (m)",
    "tension range",
    "max orientation error (deg)",
    "DIB-active (s)",
    "verdict",
];

/// The table, then one line per missed mark.
pub fn table(rows: &[Row]) -> String {
    let cells: Vec<[String; 8]> = rows
        .iter()
        .map(|r| {
            [
                r.scenario.clone(),
                r.goal.clone(),
                r.time.clone(),
                r.clearance.clone(),
                r.tensions.clone(),
                r.orientation.clone(),
                r.dib.clone(),
                r.verdict.to_uppercase(),
            ]
        })
        .collect();
    let mut w = HEAD.map(str::len);
    for c in &cells {
        for (i, x) in c.iter().enumerate() {
            w[i] = w[i].max(x.len());
        }
    }
    let line = |c: &[String]| {
        let parts: Vec<String> = c
            .iter()
            .enumerate()
            .map(|(i, x)| format!("{x:<width$}", width = w[i]))
            .collect();
        format!("| {} |\n", parts.join(" | "))
    };
    let mut s = line(&HEAD.map(String::from));
    let rule: Vec<String> = w.iter().map(|&n| "-".repeat(n)).collect();
    s.push_str(&format!("|-{}-|\n", rule.join("-|-")));
    for c in &cells {
        s.push_str(&line(c));
    }
    for r in rows {
        for m in &r.missed {
            if r.verdict == "error" {
                s.push_str(&format!("{}: no report ({m})\n", r.scenario));
            } else {
                s.push_str(&format!("{} missed {m}\n", r.scenario));
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn report(verdict: &str) -> Value {
        json!({
            "scenario": "translation",
            "outcome": {
                "goal_reached": true, "time_to_goal_s": 87.26,
                "min_clearance_cable_m": 0.62, "min_clearance_uav_m": 0.381,
                "tension_min_n": 1.273, "tension_max_n": 3.589,
                "max_orientation_error_deg": 0.2326, "dib_active_s": 3.095,
                "verdict": verdict,
                "marks": [
                    {"name": "goal reached", "value": "at 87.3 s", "limit": "reached", "pass": true},
                    {"name": "tensions (N)", "value": "1.273 .. 3.589", "limit": "within [0.1, 10]",
                     "pass": verdict == "pass"},
                ],
            }
        })
    }

    #[test]
    fn a_row_shows_the_outcome_and_the_missed_marks() {
        let r = Row::from_report(&report("pass"));
        assert_eq!(r.clearance, "0.381");
        assert_eq!(r.tensions, "1.27-3.59 N");
        assert_eq!((r.goal.as_str(), r.time.as_str()), ("yes", "87.3"));
        assert!(r.passed() && r.missed.is_empty());
        let bad = Row::from_report(&report("fail"));
        assert!(!bad.passed());
        assert_eq!(
            bad.missed,
            vec!["tensions (N): 1.273 .. 3.589 (within [0.1, 10])"]
        );
        let t = table(&[r, bad]);
        assert_eq!(t.lines().count(), 5, "{t}");
        assert!(t.contains("| PASS") && t.contains("| FAIL"), "{t}");
        assert!(
            t.ends_with("translation missed tensions (N): 1.273 .. 3.589 (within [0.1, 10])\n")
        );
    }

    #[test]
    fn a_missing_report_is_an_error_row() {
        let r = Row::from_path(Path::new("/nonexistent/rotation"));
        assert_eq!(r.scenario, "rotation");
        assert_eq!(r.verdict, "error");
        assert!(!r.passed());
        assert!(r.missed[0].contains("report.json"), "{:?}", r.missed);
        assert!(table(&[r]).contains("rotation: no report (/nonexistent/rotation/report.json"));
    }
}
