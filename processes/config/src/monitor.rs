//! `[monitor]`: statistics, recording, the live view and the settle bounds the outcome checks.
//!
//! Intervals in ms, settle bounds in m, deg and s, rates per simulated second (Hz).

use crate::error::{Check, invalid, positive};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Monitor {
    /// How often processes publish their running statistics (ms).
    pub stats_interval_ms: f64,
    /// Hover accuracy the outcome checks after each disturbance ends (m, deg) and how fast (s).
    pub settle_position_m: f64,
    pub settle_orientation_deg: f64,
    pub settle_time_s: f64,
    /// Record every sample of the session into DIR/session.mcap.
    pub record: bool,
    /// Serve the live view (Foxglove WebSocket protocol) on 127.0.0.1 at this port; absent: off.
    pub live_port: Option<u16>,
    /// Rate of the 3D scene channel, per simulated second (Hz).
    pub scene_hz: f64,
}

impl Default for Monitor {
    fn default() -> Self {
        Self {
            stats_interval_ms: 100.0,
            settle_position_m: 0.02,
            settle_orientation_deg: 1.0,
            settle_time_s: 5.0,
            record: true,
            live_port: None,
            scene_hz: 30.0,
        }
    }
}

impl Monitor {
    /// `plant_dt` (s): the scene is sampled from plant states, so it cannot be faster.
    pub fn validate(&self, plant_dt: f64) -> Check {
        positive("monitor.stats_interval_ms", self.stats_interval_ms)?;
        positive("monitor.settle_position_m", self.settle_position_m)?;
        positive(
            "monitor.settle_orientation_deg",
            self.settle_orientation_deg,
        )?;
        positive("monitor.settle_time_s", self.settle_time_s)?;
        positive("monitor.scene_hz", self.scene_hz)?;
        if self.scene_hz * plant_dt > 1.0 {
            return Err(invalid(
                "monitor.scene_hz",
                format!("{} Hz", self.scene_hz),
                format!("is faster than the plant ({} Hz)", 1.0 / plant_dt),
            ));
        }
        if let Some(port) = self.live_port
            && port < 1024
        {
            return Err(invalid(
                "monitor.live_port",
                port,
                "must be in 1024..=65535",
            ));
        }
        Ok(())
    }
}
