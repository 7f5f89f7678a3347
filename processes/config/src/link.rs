//! `[link]`: what the link between the operator's station and the vehicle does to the samples
//! that cross it (the operator command one way, the plant state the other), injected on
//! purpose for studies and tests; a clean link by default.
//!
//! Split across machines (`--role station|vehicle`), each side's bridge injects it on what it
//! receives. On one machine (`--role all`) the haptic process emulates it on its own input and
//! output with the same semantics, in both clock modes: in lockstep on simulated time, so a
//! study of delay is deterministic. Delays in ms, each way.

use crate::error::{Check, invalid, non_negative};
use serde::{Deserialize, Serialize};

/// Longest delay or jitter one way (ms).
pub const MAX_LINK_DELAY_MS: f64 = 2000.0;

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Link {
    /// Delay each way (ms).
    pub delay_ms: f64,
    /// Each sample's delay varies by up to +- this (ms); order is kept, as TCP keeps it.
    pub jitter_ms: f64,
    /// Probability in [0, 1) that a sample is lost, each way.
    pub loss: f64,
}

impl Link {
    /// A link that does nothing to what crosses it.
    pub fn is_clean(&self) -> bool {
        self.delay_ms == 0.0 && self.jitter_ms == 0.0 && self.loss == 0.0
    }

    pub fn validate(&self) -> Check {
        for (field, v) in [
            ("link.delay_ms", self.delay_ms),
            ("link.jitter_ms", self.jitter_ms),
        ] {
            non_negative(field, v)?;
            if v > MAX_LINK_DELAY_MS {
                return Err(invalid(
                    field,
                    v,
                    format!("must not exceed {MAX_LINK_DELAY_MS} ms"),
                ));
            }
        }
        if !(self.loss.is_finite() && (0.0..1.0).contains(&self.loss)) {
            return Err(invalid("link.loss", self.loss, "must be in [0, 1)"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_link_is_refused_by_name() {
        assert!(Link::default().is_clean());
        assert!(Link::default().validate().is_ok());
        let bad = |l: Link| l.validate().unwrap_err().to_string();
        assert!(
            bad(Link {
                loss: 1.0,
                ..Default::default()
            })
            .contains("link.loss")
        );
        assert!(
            bad(Link {
                delay_ms: -1.0,
                ..Default::default()
            })
            .contains("link.delay_ms")
        );
        assert!(
            bad(Link {
                jitter_ms: f64::NAN,
                ..Default::default()
            })
            .contains("link.jitter_ms")
        );
        assert!(
            bad(Link {
                delay_ms: 2500.0,
                ..Default::default()
            })
            .contains("2000")
        );
    }
}
