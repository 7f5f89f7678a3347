//! The launcher's restarts: it is the authority on why a process went (died with a signal or
//! an exit code, or stalled) and when, so it appends one JSON line per restart to
//! `DIR/`[`FILE`] as it happens (one write each, nothing buffered: a crash loses none). The
//! report reads them back into `faults.restarts`, with the downtime the sample streams show.
//!
//! Reading is bounded and never fails: at most [`MAX_BYTES`] and [`MAX_LINES`] lines are read,
//! a malformed line is counted and skipped, and at most [`MAX_LISTED`] restarts are listed (the
//! per-process counts include every valid line read).

use serde_json::{Value, json};
use std::io::Read;
use std::path::Path;

/// The restart log in the session's output directory.
pub const FILE: &str = "restarts.jsonl";
/// Lines read; the rest are skipped (the launcher writes at most 3 x `max_restarts` <= 3000).
pub const MAX_LINES: usize = 4096;
/// Bytes read.
pub const MAX_BYTES: u64 = 1 << 20;
/// Restarts listed in the report.
pub const MAX_LISTED: usize = 256;
/// Longest text field kept (process, cause, detail).
const MAX_FIELD: usize = 200;

/// Why the launcher restarted a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// It exited or was killed (`detail` says how).
    Died,
    /// It ran no cycle for `processes.<name>.stall_ms`; the launcher killed it.
    Stalled,
}

impl Cause {
    pub fn as_str(self) -> &'static str {
        match self {
            Cause::Died => "died",
            Cause::Stalled => "stalled",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        match s {
            "died" => Some(Cause::Died),
            "stalled" => Some(Cause::Stalled),
            _ => None,
        }
    }
}

/// One restart, as the launcher writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Restart {
    pub process: String,
    pub cause: Cause,
    /// How it died (`killed by SIGKILL (9)`, `exit code 1`) or how long it stalled.
    pub detail: String,
    /// The how-many-th restart of this process in the session (from 1).
    pub count: u32,
    /// Session (simulated) time when the launcher noticed, if known.
    pub at_s: Option<f64>,
    /// CLOCK_MONOTONIC ns when the launcher noticed (the samples' publish stamps use the same
    /// clock, so the report can find the silence around it).
    pub at_ns: u64,
}

impl Restart {
    /// The line the launcher appends (with its newline).
    pub fn to_line(&self) -> String {
        let mut s = json!({
            "process": self.process,
            "cause": self.cause.as_str(),
            "detail": self.detail,
            "count": self.count,
            "at_s": self.at_s,
            "at_ns": self.at_ns,
        })
        .to_string();
        s.push('\n');
        s
    }

    fn from_line(line: &str) -> Option<Self> {
        let v: Value = serde_json::from_str(line).ok()?;
        let text = |k: &str| {
            v[k].as_str()
                .filter(|s| !s.is_empty() && s.len() <= MAX_FIELD)
                .map(str::to_string)
        };
        let process = text("process")?;
        if !acts_shm_types::topology::process_names().contains(&process.as_str()) {
            return None;
        }
        Some(Self {
            process,
            cause: Cause::parse(v["cause"].as_str()?)?,
            detail: v["detail"]
                .as_str()
                .filter(|s| s.len() <= MAX_FIELD)
                .unwrap_or_default()
                .to_string(),
            count: u32::try_from(v["count"].as_u64()?).ok()?,
            at_s: match &v["at_s"] {
                Value::Null => None,
                x => Some(x.as_f64().filter(|t| t.is_finite() && *t >= 0.0)?),
            },
            at_ns: v["at_ns"].as_u64()?,
        })
    }
}

/// The restarts of one session, as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Restarts {
    /// The first [`MAX_LISTED`] valid lines, in order.
    pub listed: Vec<Restart>,
    /// Valid lines per process (all of them, listed or not).
    pub counts: Vec<(String, u64)>,
    /// Malformed lines, and lines beyond [`MAX_LINES`] or [`MAX_BYTES`].
    pub skipped: u64,
}

/// No restarts (every process at 0).
impl Default for Restarts {
    fn default() -> Self {
        Self {
            listed: Vec::new(),
            counts: acts_shm_types::topology::process_names()
                .iter()
                .map(|n| (n.to_string(), 0))
                .collect(),
            skipped: 0,
        }
    }
}

impl Restarts {
    pub fn parse(text: &str) -> Self {
        let mut r = Self::default();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            if i >= MAX_LINES {
                r.skipped += 1;
                continue;
            }
            match Restart::from_line(line) {
                Some(x) => {
                    if let Some(c) = r.counts.iter_mut().find(|c| c.0 == x.process) {
                        c.1 += 1;
                    }
                    if r.listed.len() < MAX_LISTED {
                        r.listed.push(x);
                    }
                }
                None => r.skipped += 1,
            }
        }
        r
    }

    /// `dir/`[`FILE`]; none when there is no file (a session without restarts).
    pub fn read(dir: &Path) -> Self {
        let mut bytes = Vec::new();
        let mut truncated = false;
        if let Ok(f) = std::fs::File::open(dir.join(FILE)) {
            let _ = f.take(MAX_BYTES + 1).read_to_end(&mut bytes);
            if bytes.len() as u64 > MAX_BYTES {
                // Keep whole lines only: the cut one counts as skipped.
                bytes.truncate(MAX_BYTES as usize);
                let end = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
                bytes.truncate(end);
                truncated = true;
            }
        }
        let mut r = Self::parse(&String::from_utf8_lossy(&bytes));
        r.skipped += u64::from(truncated);
        r
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().map(|c| c.1).sum()
    }

    /// The report's `faults.restarts`, `faults.restart_counts` and
    /// `faults.restart_lines_skipped`; `downtime_ms(process, at_ns)` is how long the process's
    /// output was silent around its restart (until it published again), if the streams show it.
    pub fn json(&self, downtime_ms: impl Fn(&str, u64) -> Option<f64>) -> (Value, Value, Value) {
        let listed = self
            .listed
            .iter()
            .map(|r| {
                json!({
                    "process": r.process,
                    "cause": r.cause.as_str(),
                    "detail": r.detail,
                    "count": r.count,
                    "at_s": r.at_s,
                    "downtime_ms": downtime_ms(&r.process, r.at_ns),
                })
            })
            .collect::<Vec<_>>();
        let counts: serde_json::Map<String, Value> = self
            .counts
            .iter()
            .map(|(p, n)| (p.clone(), json!(n)))
            .collect();
        (json!(listed), Value::Object(counts), json!(self.skipped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn restart(process: &str, cause: Cause, count: u32) -> Restart {
        Restart {
            process: process.into(),
            cause,
            detail: "killed by SIGKILL (9)".into(),
            count,
            at_s: Some(2.5),
            at_ns: 1_000_000_000,
        }
    }

    #[test]
    fn lines_round_trip() {
        let a = restart("generator", Cause::Stalled, 1);
        let b = Restart {
            at_s: None,
            ..restart("haptic", Cause::Died, 2)
        };
        let text = a.to_line() + &b.to_line();
        assert_eq!(text.lines().count(), 2);
        let r = Restarts::parse(&text);
        assert_eq!(r.listed, [a, b]);
        assert_eq!(r.skipped, 0);
        assert_eq!(r.total(), 2);
        assert!(r.counts.contains(&("generator".into(), 1)));
        assert!(r.counts.contains(&("plant".into(), 0)));
    }

    #[test]
    fn malformed_lines_are_counted_and_skipped() {
        let good = restart("controller", Cause::Died, 1).to_line();
        let text = [
            "not json",
            "{\"process\":\"controller\"}",
            "{\"process\":\"nobody\",\"cause\":\"died\",\"count\":1,\"at_ns\":5}",
            "{\"process\":\"haptic\",\"cause\":\"bored\",\"count\":1,\"at_ns\":5}",
            "{\"process\":\"haptic\",\"cause\":\"died\",\"count\":-1,\"at_ns\":5}",
            "{\"process\":\"haptic\",\"cause\":\"died\",\"count\":1,\"at_ns\":5,\"at_s\":\"x\"}",
            "",
            good.trim_end(),
            "{\"process\":\"haptic\",\"cause\":\"died\"", // a line cut short by a crash
        ]
        .join("\n");
        let r = Restarts::parse(&text);
        assert_eq!(r.listed.len(), 1);
        assert_eq!(r.listed[0].process, "controller");
        assert_eq!(r.skipped, 7);
    }

    #[test]
    fn reading_is_bounded() {
        let line = restart("generator", Cause::Died, 1).to_line();
        let r = Restarts::parse(&line.repeat(MAX_LINES + 10));
        assert_eq!(r.listed.len(), MAX_LISTED);
        assert_eq!(r.total(), MAX_LINES as u64);
        assert_eq!(r.skipped, 10);

        let dir = std::env::temp_dir().join(format!("acts-restarts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(Restarts::read(&dir).total(), 0, "no file: no restarts");
        // A file over MAX_BYTES: whole lines up to the limit, the cut one skipped.
        let n = (MAX_BYTES as usize / line.len()) + 100;
        std::fs::write(dir.join(FILE), line.repeat(n)).unwrap();
        let r = Restarts::read(&dir);
        let fit = MAX_BYTES as usize / line.len();
        assert_eq!(r.total() as usize, fit.min(MAX_LINES));
        assert!(r.skipped >= 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_report_section_has_every_restart_with_its_downtime() {
        let text = restart("generator", Cause::Stalled, 1).to_line()
            + &restart("haptic", Cause::Died, 1).to_line();
        let r = Restarts::parse(&text);
        let (listed, counts, skipped) =
            r.json(|p, at| (p == "generator" && at == 1_000_000_000).then_some(63.5));
        assert_eq!(listed[0]["process"], "generator");
        assert_eq!(listed[0]["cause"], "stalled");
        assert_eq!(listed[0]["at_s"], 2.5);
        assert_eq!(listed[0]["downtime_ms"], 63.5);
        assert_eq!(listed[1]["downtime_ms"], Value::Null);
        assert_eq!(counts["generator"], 1);
        assert_eq!(counts["controller"], 0);
        assert_eq!(skipped, 0);
    }
}
