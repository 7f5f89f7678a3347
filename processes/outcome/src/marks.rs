//! The scenario's marks (`[marks]` of the config) judged against a report's `outcome`.
//!
//! Pure and on the JSON outcome, so the monitor and `acts-report` (from a recording) judge
//! alike. Units as in the outcome: m, N, deg, s.

use acts_config::Config;
use serde_json::{Value, json};

/// One judged mark.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    pub name: &'static str,
    /// What the session did, as the report prints it.
    pub value: String,
    /// What it had to do.
    pub limit: String,
    pub pass: bool,
}

impl Mark {
    pub fn to_json(&self) -> Value {
        json!({ "name": self.name, "value": self.value, "limit": self.limit, "pass": self.pass })
    }
}

fn num(o: &Value, k: &str) -> Option<f64> {
    o[k].as_f64()
}

fn show(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.3}"))
}

/// The DIB intervals `[[start, end], ...]` of an outcome (s).
fn intervals(o: &Value) -> Vec<(f64, f64)> {
    o["dib_intervals_s"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|i| Some((i[0].as_f64()?, i[1].as_f64()?)))
                .collect()
        })
        .unwrap_or_default()
}

/// Judges every mark the config sets. `end_s` is when the session's last state was taken.
pub fn judge(cfg: &Config, o: &Value, end_s: f64) -> Vec<Mark> {
    let k = &cfg.marks;
    let mut out = Vec::new();
    if k.goal_reached {
        let t = num(o, "time_to_goal_s");
        out.push(Mark {
            name: "goal reached",
            value: t.map_or("no".into(), |t| format!("at {t:.1} s")),
            limit: "reached".into(),
            pass: t.is_some(),
        });
    }
    if let Some(d) = k.min_clearance_m {
        // Cables and UAVs (the paper's Figs. 13b, 17b); no obstacle: nothing to come near.
        let c = [
            num(o, "min_clearance_cable_m"),
            num(o, "min_clearance_uav_m"),
        ]
        .into_iter()
        .flatten()
        .reduce(f64::min);
        out.push(Mark {
            name: "cable/UAV clearance (m)",
            value: show(c),
            limit: format!(">= {d}"),
            pass: c.is_none_or(|c| c >= d),
        });
    }
    if let Some(d) = k.min_uav_separation_m {
        let c = num(o, "min_uav_separation_m");
        out.push(Mark {
            name: "UAV separation (m)",
            value: show(c),
            limit: format!(">= {d}"),
            pass: c.is_some_and(|c| c >= d),
        });
    }
    if k.tensions_within_limits {
        let (lo, hi) = (cfg.limits.tension_min, cfg.limits.tension_max);
        let (a, b) = (num(o, "tension_min_n"), num(o, "tension_max_n"));
        out.push(Mark {
            name: "tensions (N)",
            value: format!("{} .. {}", show(a), show(b)),
            limit: format!("within [{lo}, {hi}]"),
            pass: matches!((a, b), (Some(a), Some(b)) if a >= lo && b <= hi),
        });
    }
    if let Some(d) = k.max_orientation_error_deg {
        let e = num(o, "max_orientation_error_deg");
        out.push(Mark {
            name: "orientation error (deg)",
            value: show(e),
            limit: format!("< {d}"),
            pass: e.is_some_and(|e| e < d),
        });
    }
    if let Some(d) = k.max_rms_position_error_m {
        let e = num(o, "payload_rms_tracking_error_m");
        out.push(Mark {
            name: "RMS position error (m)",
            value: show(e),
            limit: format!("< {d}"),
            pass: e.is_some_and(|e| e < d),
        });
    }
    if k.passive {
        let e = num(o, "tank_excess_j");
        out.push(Mark {
            name: "energy into the device (J)",
            value: format!(
                "{} of bound {}",
                show(num(o, "tank_injected_j")),
                show(num(o, "tank_bound_j"))
            ),
            limit: "<= bound".into(),
            // Rounding of the sums only: the tank's own test holds it to 1e-12.
            pass: e.is_some_and(|e| e <= 1e-9),
        });
    }
    if k.no_collisions {
        let c = o["collisions"].as_u64();
        out.push(Mark {
            name: "collisions",
            value: c.map_or("-".into(), |c| c.to_string()),
            limit: "0".into(),
            pass: c == Some(0),
        });
    }
    let dib = intervals(o);
    if k.dib_active {
        let s = num(o, "dib_active_s").unwrap_or(0.0);
        out.push(Mark {
            name: "DIB active (s)",
            value: format!("{s:.2} in {} interval(s)", dib.len()),
            limit: "> 0".into(),
            pass: s > 0.0,
        });
    }
    if k.dib_released_after_shrink {
        let shrink = num(o, "operator_shrink_start_s");
        // Interval ends are the first tick without the DIB, or the session's end if it held.
        let released = shrink.and_then(|t| {
            dib.iter()
                .find(|(a, b)| *a <= t && t <= *b)
                .map(|&(_, b)| b < end_s)
        });
        out.push(Mark {
            name: "DIB released by the squeeze",
            value: match (shrink, released) {
                (None, _) => "never shrank".into(),
                (Some(t), None) => format!("shrank at {t:.1} s outside any DIB interval"),
                (Some(t), Some(r)) => {
                    format!(
                        "shrank at {t:.1} s, {}",
                        if r { "released" } else { "held" }
                    )
                }
            },
            limit: "shrink inside a DIB interval that ends".into(),
            pass: released == Some(true),
        });
    }
    if k.disturbances_recovered {
        let ph = o["disturbances"].as_array().cloned().unwrap_or_default();
        let bad: Vec<String> = ph
            .iter()
            .filter(|p| p["recovered"] != true)
            .filter_map(|p| p["name"].as_str().map(str::to_string))
            .collect();
        out.push(Mark {
            name: "disturbances recovered",
            value: if ph.is_empty() {
                "no phase".into()
            } else if bad.is_empty() {
                format!("all {}", ph.len())
            } else {
                format!("not {}", bad.join(", "))
            },
            limit: format!(
                "within {} m / {} deg {} s after each",
                cfg.monitor.settle_position_m,
                cfg.monitor.settle_orientation_deg,
                cfg.monitor.settle_time_s
            ),
            pass: !ph.is_empty() && bad.is_empty(),
        });
    }
    out
}

/// `pass` when every mark passes, `fail` when one does not, `none` without marks.
pub fn verdict(marks: &[Mark]) -> &'static str {
    if marks.is_empty() {
        "none"
    } else if marks.iter().all(|m| m.pass) {
        "pass"
    } else {
        "fail"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome() -> Value {
        json!({
            "time_to_goal_s": 80.5,
            "min_clearance_cable_m": 0.62, "min_clearance_uav_m": 0.38,
            "min_clearance_payload_m": 0.9,
            "tension_min_n": 1.2, "tension_max_n": 3.6,
            "max_orientation_error_deg": 0.23,
            "payload_rms_tracking_error_m": 0.0006,
            "collisions": 0,
            "dib_active_s": 3.1, "dib_intervals_s": [[24.6, 27.7]],
            "operator_shrink_start_s": 26.0,
            "disturbances": [],
        })
    }

    fn translation_marks() -> Config {
        let mut c = Config::default();
        c.goal.position = Some([-15.0, 5.0, 1.0]);
        c.marks.goal_reached = true;
        c.marks.min_clearance_m = Some(0.3);
        c.marks.tensions_within_limits = true;
        c.marks.max_orientation_error_deg = Some(0.3);
        c.marks.no_collisions = true;
        c.marks.dib_active = true;
        c.marks.dib_released_after_shrink = true;
        c
    }

    #[test]
    fn a_session_that_meets_every_mark_passes() {
        let m = judge(&translation_marks(), &outcome(), 100.0);
        assert_eq!(m.len(), 7);
        assert!(m.iter().all(|m| m.pass), "{m:?}");
        assert_eq!(verdict(&m), "pass");
        // The clearance mark is the smaller of cables and UAVs, not the payload's.
        assert_eq!(m[1].value, "0.380");
    }

    #[test]
    fn each_missed_mark_fails_the_verdict() {
        let cfg = translation_marks();
        let miss = |k: &str, v: Value| {
            let mut o = outcome();
            o[k] = v;
            let m = judge(&cfg, &o, 100.0);
            assert_eq!(verdict(&m), "fail", "{k}: {m:?}");
            m.into_iter().filter(|m| !m.pass).count()
        };
        assert_eq!(miss("time_to_goal_s", Value::Null), 1);
        assert_eq!(miss("min_clearance_uav_m", json!(0.29)), 1);
        assert_eq!(miss("tension_min_n", json!(0.05)), 1);
        assert_eq!(miss("tension_max_n", json!(46.0)), 1);
        assert_eq!(miss("max_orientation_error_deg", json!(0.3)), 1);
        assert_eq!(miss("collisions", json!(2)), 1);
        // Shrinking before the DIB blocked it, or a DIB that never releases.
        assert_eq!(miss("operator_shrink_start_s", json!(20.0)), 1);
        assert_eq!(miss("dib_intervals_s", json!([[24.6, 100.0]])), 1);
        assert_eq!(miss("dib_active_s", json!(0.0)), 1);
    }

    #[test]
    fn disturbance_phases_must_all_recover_and_no_marks_is_no_verdict() {
        let mut cfg = Config::default();
        assert_eq!(verdict(&judge(&cfg, &outcome(), 10.0)), "none");
        cfg.disturbances.preset = acts_config::DisturbancePreset::Paper;
        cfg.marks.disturbances_recovered = true;
        let mut o = outcome();
        o["disturbances"] = json!([
            {"name": "D1", "recovered": true}, {"name": "D2", "recovered": false}
        ]);
        let m = judge(&cfg, &o, 66.0);
        assert!(!m[0].pass);
        assert_eq!(m[0].value, "not D2");
        o["disturbances"][1]["recovered"] = json!(true);
        assert!(judge(&cfg, &o, 66.0)[0].pass);
        // A session too short to hold any phase does not pass.
        o["disturbances"] = json!([]);
        assert!(!judge(&cfg, &o, 66.0)[0].pass);
    }

    #[test]
    fn uav_separation_mark_fails_on_overlap() {
        let mut c = Config::default();
        c.marks.min_uav_separation_m = Some(0.1);
        let mut o = outcome();
        for (sep, pass) in [(0.186, true), (0.1, true), (0.099, false), (-0.21, false)] {
            o["min_uav_separation_m"] = json!(sep);
            let m = judge(&c, &o, 100.0);
            assert_eq!(m.len(), 1);
            assert_eq!(
                (m[0].name, m[0].pass),
                ("UAV separation (m)", pass),
                "{sep}"
            );
        }
        // Not measured (no report of it): not passed.
        o["min_uav_separation_m"] = Value::Null;
        assert!(!judge(&c, &o, 100.0)[0].pass);
    }
}
