//! `[[inject]]`: faults injected on purpose, for tests and fault campaigns (none by default).
//!
//! Each entry makes one process corrupt its own output for a while, just before publishing:
//! `nan` puts a NaN into a number its readers need, `garbage` replaces every number and count
//! with random bits (seeded by `seed`, so a campaign repeats); `crash` makes it abort at `at_s`
//! (not again after its restart). Readers refuse such samples
//! (they count as missing) and hold; the session must go on. Times in s of session time
//! (simulated in lockstep, wall-clock in realtime).
//!
//! ```toml
//! [[inject]]
//! process = "controller"
//! kind = "nan"
//! at_s = 5.0
//! for_s = 0.1
//! ```

use crate::MAX_DURATION_S;
use crate::choice::choice;
use crate::error::{Check, invalid, non_negative, positive_at_most};
use serde::{Deserialize, Serialize};

/// Most injections in one config.
pub const MAX_INJECTIONS: usize = 64;

choice! {
    /// What an injection does to the samples.
    pub enum InjectKind in "inject.kind" {
        /// One number the readers need becomes NaN.
        Nan = "nan",
        /// Every number and count becomes random bits.
        Garbage = "garbage",
        /// The process aborts at `at_s` (SIGABRT, as a fatal bug would), once: a restarted
        /// process does not crash again. Deterministic where a SIGKILL from outside is not.
        Crash = "crash",
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Inject {
    /// The process whose output is corrupted: haptic, generator, controller or plant.
    pub process: String,
    pub kind: InjectKind,
    /// When it starts (s).
    pub at_s: f64,
    /// How long it lasts (s); needed by `nan` and `garbage`, not by `crash`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub for_s: Option<f64>,
}

impl Inject {
    /// Whether this injection acts on `process` at session time `t` (s); a crash from `at_s`
    /// on (its process aborts at the first cycle there).
    pub fn active(&self, process: &str, t: f64) -> bool {
        let end = match self.kind {
            InjectKind::Crash => f64::INFINITY,
            _ => self.at_s + self.for_s.unwrap_or(0.0),
        };
        self.process == process && t >= self.at_s && t < end
    }
}

pub fn validate(list: &[Inject]) -> Check {
    if list.len() > MAX_INJECTIONS {
        return Err(invalid(
            "inject",
            format!("{} entries", list.len()),
            format!("at most {MAX_INJECTIONS}"),
        ));
    }
    for (i, j) in list.iter().enumerate() {
        if !acts_shm_types::topology::process_names().contains(&j.process.as_str()) {
            return Err(invalid(
                format!("inject[{i}].process"),
                format!("{:?}", j.process),
                "must be haptic, generator, controller or plant",
            ));
        }
        non_negative(&format!("inject[{i}].at_s"), j.at_s)?;
        if j.at_s > MAX_DURATION_S {
            return Err(invalid(
                format!("inject[{i}].at_s"),
                j.at_s,
                format!("is after the longest session ({MAX_DURATION_S} s)"),
            ));
        }
        let field = format!("inject[{i}].for_s");
        match (j.kind, j.for_s) {
            (InjectKind::Crash, None) => {}
            (InjectKind::Crash, Some(d)) => {
                return Err(invalid(
                    field,
                    d,
                    "means nothing for kind \"crash\"; leave it out",
                ));
            }
            (_, None) => {
                return Err(invalid(
                    field,
                    "missing",
                    "kinds nan and garbage need a duration",
                ));
            }
            (_, Some(d)) => positive_at_most(&field, d, MAX_DURATION_S, " s")?,
        }
    }
    Ok(())
}
