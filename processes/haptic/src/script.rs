//! `script` driver: timed operator commands read from the config.
//!
//! Each step holds from its start time `t` until the next step's; before the first step and
//! for an empty script the command is zero (no operator input). Units: m/s, rad/s.

use acts_config::ScriptStep;
use acts_shm_types::HapticCommand;

#[derive(Debug, Clone)]
pub struct ScriptDriver {
    steps: Vec<ScriptStep>,
    cursor: usize,
}

impl ScriptDriver {
    /// Steps must be sorted by time (the config validation checks it).
    pub fn new(steps: Vec<ScriptStep>) -> Self {
        Self { steps, cursor: 0 }
    }

    /// The command active at session time `t` (s). Amortised O(1) for increasing `t`.
    pub fn command_at(&mut self, t: f64) -> HapticCommand {
        if self.cursor < self.steps.len() && self.steps[self.cursor].t > t {
            self.cursor = 0; // time went back (a new session): search from the start
        }
        while self.cursor + 1 < self.steps.len() && self.steps[self.cursor + 1].t <= t {
            self.cursor += 1;
        }
        let mut c = HapticCommand {
            device_ok: 1,
            ..Default::default()
        };
        if let Some(s) = self.steps.get(self.cursor)
            && s.t <= t
        {
            c.velocity = s.velocity;
            c.rpy_rate = s.rpy_rate;
            c.elevation_rate = s.elevation_rate;
            c.mode = if s.rpy_rate.iter().any(|x| *x != 0.0) {
                1
            } else {
                0
            };
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(t: f64, vx: f64) -> ScriptStep {
        ScriptStep {
            t,
            velocity: [vx, 0.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn empty_script_means_no_input() {
        let mut d = ScriptDriver::new(vec![]);
        let c = d.command_at(3.0);
        assert_eq!(c.velocity, [0.0; 3]);
        assert_eq!(c.elevation_rate, 0.0);
        assert_eq!(c.device_ok, 1);
    }

    #[test]
    fn steps_hold_until_the_next() {
        let mut d = ScriptDriver::new(vec![step(1.0, 0.2), step(2.0, -0.1), step(4.0, 0.0)]);
        assert_eq!(d.command_at(0.5).velocity[0], 0.0);
        assert_eq!(d.command_at(1.0).velocity[0], 0.2);
        assert_eq!(d.command_at(1.999).velocity[0], 0.2);
        assert_eq!(d.command_at(2.0).velocity[0], -0.1);
        assert_eq!(d.command_at(10.0).velocity[0], 0.0);
        // A restarted clock starts over.
        assert_eq!(d.command_at(1.5).velocity[0], 0.2);
    }
}
