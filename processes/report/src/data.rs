//! A recording read back: the report (through the monitor's own tally, outcome and report
//! code, so it equals the monitor's) and the time series and timing samples the figures need.
//!
//! Units in the rows: s, m, N, deg for angles (roll-pitch-yaw; cable azimuth and elevation of
//! the world direction n_i, as the generator's desired and reference diagnostics), m/s and
//! rad/s for rates.

use crate::ReportError;
use acts_config::Config;
use acts_kit::stats::Hist;
use acts_model::polar::angles_from_direction;
use acts_model::so3::rpy_from_rotation;
use acts_outcome::geometry::{Geometry, quat};
use acts_outcome::report::{self, ReportInput};
use acts_outcome::session::SessionTally;
use acts_recording::{self as recording, Contents, Item};
use acts_shm_types::{Header, MAX_UAVS};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

fn deg3(v: nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x.to_degrees(), v.y.to_degrees(), v.z.to_degrees()]
}

/// Ground truth of one plant state.
#[derive(Debug, Clone)]
pub struct StateRow {
    pub t: f64,
    pub p: [f64; 3],
    /// Payload orientation `[w, x, y, z]`.
    pub q: [f64; 4],
    pub rpy_deg: [f64; 3],
    pub uav_p: [[f64; 3]; MAX_UAVS],
    /// Cable attachment points on the payload (world).
    pub attachment: [[f64; 3]; MAX_UAVS],
    pub uav_rpy_deg: [[f64; 3]; MAX_UAVS],
    /// UAV anchor positions (where the cable hangs), comparable with the reference's chi_ref.
    pub anchor: [[f64; 3]; MAX_UAVS],
    pub tension: [f64; MAX_UAVS],
    pub dist_payload: [f64; 3],
    pub dist_uav: [[f64; 3]; MAX_UAVS],
    /// Clearance of the payload, the nearest cable and the nearest UAV (m; None: no obstacle).
    pub clearance: [Option<f64>; 3],
    pub azimuth_deg: [f64; MAX_UAVS],
    pub elevation_deg: [f64; MAX_UAVS],
}

/// One reference with the generator's diagnostics.
#[derive(Debug, Clone)]
pub struct RefRow {
    pub t: f64,
    pub p: [f64; 3],
    pub rpy_deg: [f64; 3],
    pub anchor0: [f64; 3],
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
    pub human: [f64; 3],
    pub obstacle: [f64; 3],
    pub dib: [f64; 3],
    pub human_angular: [f64; 3],
    pub dib_angular: [f64; 3],
    pub ratio_trn: f64,
    pub ratio_rot: f64,
    pub elevation_des_deg: [f64; MAX_UAVS],
    pub elevation_ref_deg: [f64; MAX_UAVS],
    pub azimuth_des_deg: [f64; MAX_UAVS],
    pub azimuth_ref_deg: [f64; MAX_UAVS],
}

/// One operator command.
#[derive(Debug, Clone)]
pub struct CmdRow {
    pub t: f64,
    pub velocity: [f64; 3],
    pub rpy_rate: [f64; 3],
    pub elevation_rate: f64,
    /// Force felt by the operator, world axes (N).
    pub feedback: [f64; 3],
}

/// One actuation: what the controller asked of the cables.
#[derive(Debug, Clone)]
pub struct ActRow {
    pub t: f64,
    /// Tensions t_r the distribution chose (N).
    pub tension_ref: [f64; MAX_UAVS],
    /// The cables' wrench on the payload f_r (Eq. 35): world force (N), then the moment about
    /// the payload's origin, world axes (N m).
    pub wrench_ref: [f64; 6],
    pub feasible: bool,
    /// The controller tracked its own braking hold (references stale or invalid).
    pub holding: bool,
}

/// Timing of one process from the recorded headers (us).
#[derive(Debug, Clone, Default)]
pub struct ProcTiming {
    /// Release (trigger input's publish, or the timer instant) to publish.
    pub response_us: Vec<f64>,
    /// Between consecutive publishes.
    pub interval_us: Vec<f64>,
    pub period_us: f64,
    /// Paced by its own timer (realtime haptic and plant): release rebuilt on the period grid.
    pub timer: bool,
    publishes: Vec<u64>,
    last_publish: Option<u64>,
}

impl ProcTiming {
    fn see(&mut self, h: &Header, trigger: Option<usize>) {
        if let Some(l) = self.last_publish {
            self.interval_us
                .push(h.publish_ns.saturating_sub(l) as f64 / 1e3);
        }
        self.last_publish = Some(h.publish_ns);
        match trigger {
            Some(i) if (i as u32) < h.input_count && h.inputs[i].publish_ns > 0 => {
                self.response_us
                    .push(h.publish_ns.saturating_sub(h.inputs[i].publish_ns) as f64 / 1e3);
            }
            Some(_) => {}
            None => self.publishes.push(h.publish_ns),
        }
    }

    /// Timer-paced: the cycle releases lie on a grid of the period with an unknown phase.
    /// Publish times modulo the period cluster just after that phase; the phase is where the
    /// largest empty arc of the circle ends. Responses longer than a period fold back.
    fn finish(&mut self) {
        if !self.timer || self.publishes.is_empty() {
            return;
        }
        let period = (self.period_us * 1e3).round().max(1.0) as u64;
        let mut r: Vec<u64> = self.publishes.iter().map(|p| p % period).collect();
        r.sort_unstable();
        let mut phase = r[0];
        let mut gap = r[0] + period - r[r.len() - 1];
        for w in r.windows(2) {
            if w[1] - w[0] > gap {
                gap = w[1] - w[0];
                phase = w[1];
            }
        }
        self.response_us = self
            .publishes
            .iter()
            .map(|p| ((p % period + period - phase) % period) as f64 / 1e3)
            .collect();
    }
}

#[derive(Debug, Clone, Default)]
pub struct Timing {
    pub mode: String,
    pub processes: BTreeMap<String, ProcTiming>,
    /// Operator command stamp to the first plant state carrying it (us).
    pub chain_us: Vec<f64>,
    pub floor_us: Vec<f64>,
    last_origin: Option<u64>,
}

/// Which input of each process triggers its cycle (index in `Header::inputs`), None: its timer.
/// From the processes' mains: inputs are (state) haptic, (command, state) generator,
/// (reference, state) controller, (actuation) plant.
pub fn trigger(process: &str, mode: &str) -> Option<usize> {
    match (process, mode) {
        ("haptic" | "plant", "realtime") => None,
        ("generator", "realtime") => Some(1),
        _ => Some(0),
    }
}

pub struct Loaded {
    pub cfg: Config,
    pub report: Value,
    pub contents: Contents,
    pub states: Vec<StateRow>,
    pub refs: Vec<RefRow>,
    pub cmds: Vec<CmdRow>,
    pub acts: Vec<ActRow>,
    pub timing: Timing,
    pub count: usize,
}

fn rpy_deg_of(q: &[f64; 4]) -> [f64; 3] {
    deg3(rpy_from_rotation(quat(q).to_rotation_matrix().matrix()))
}

fn clearance(x: f64) -> Option<f64> {
    (x < f64::MAX / 2.0).then_some(x)
}

pub fn load(path: &Path) -> Result<Loaded, ReportError> {
    let bytes = std::fs::read(path).map_err(|e| ReportError::io(path, e))?;
    let head = recording::head(&bytes);
    let missing = |what: String| ReportError::NotAnActsRecording {
        path: path.into(),
        what,
    };
    let text = head
        .config_text()
        .ok_or_else(|| missing(format!("no {} attachment", recording::CONFIG_ATTACHMENT)))?;
    let cfg = Config::parse(&text)?;
    let session = head
        .metadata
        .get(recording::META_SESSION)
        .ok_or_else(|| missing(format!("no {} metadata", recording::META_SESSION)))?;
    let meta: Value = session
        .get("meta_json")
        .and_then(|s| serde_json::from_str(s).ok())
        .unwrap_or(Value::Null);
    let mode = session.get("mode").cloned().unwrap_or_default();
    let geo = Geometry::from_config(&cfg);
    let m = geo.count;
    let dt = cfg.plant.dt;

    let mut tally = SessionTally::new(&cfg, mode == "realtime");
    let mut floor = Hist::new();
    let mut timing = Timing {
        mode: mode.clone(),
        ..Default::default()
    };
    for p in acts_shm_types::topology::process_names() {
        let t = cfg_timing(&cfg, p);
        timing.processes.insert(
            p.to_string(),
            ProcTiming {
                period_us: t,
                timer: trigger(p, &mode).is_none(),
                ..Default::default()
            },
        );
    }
    let mut states = Vec::new();
    let mut refs = Vec::new();
    let mut cmds = Vec::new();
    let mut acts = Vec::new();
    let see = |timing: &mut Timing, p: &str, h: &Header| {
        let trig = trigger(p, &timing.mode);
        if let Some(t) = timing.processes.get_mut(p) {
            t.see(h, trig);
        }
    };
    let contents = recording::read(&bytes, |item| match item {
        Item::State(h, s) => {
            tally.on_state(h, s);
            see(&mut timing, "plant", h);
            if h.origin_ns > 0 && timing.last_origin != Some(h.origin_seq) {
                timing.last_origin = Some(h.origin_seq);
                timing
                    .chain_us
                    .push(h.publish_ns.saturating_sub(h.origin_ns) as f64 / 1e3);
            }
            let pose = geo.pose(&s.truth);
            let mut row = StateRow {
                t: s.time_s,
                p: s.truth.payload_position,
                q: s.truth.payload_orientation,
                rpy_deg: rpy_deg_of(&s.truth.payload_orientation),
                uav_p: s.truth.uav_position,
                uav_rpy_deg: [[0.0; 3]; MAX_UAVS],
                attachment: [[0.0; 3]; MAX_UAVS],
                anchor: [[0.0; 3]; MAX_UAVS],
                tension: s.truth.tension,
                dist_payload: s.disturbance_payload,
                dist_uav: s.disturbance_uav,
                clearance: [
                    clearance(s.clearance_payload),
                    clearance(
                        s.clearance_cable[..m]
                            .iter()
                            .cloned()
                            .fold(f64::MAX, f64::min),
                    ),
                    clearance(
                        s.clearance_uav[..m]
                            .iter()
                            .cloned()
                            .fold(f64::MAX, f64::min),
                    ),
                ],
                azimuth_deg: [0.0; MAX_UAVS],
                elevation_deg: [0.0; MAX_UAVS],
            };
            for i in 0..m {
                row.uav_rpy_deg[i] = rpy_deg_of(&s.truth.uav_orientation[i]);
                row.anchor[i] = pose.anchor[i].into();
                row.attachment[i] = pose.attachment[i].into();
                // World cable direction n_i, as the generator's des/ref diagnostics are.
                let n = pose.anchor[i] - pose.attachment[i];
                let (el, az) = angles_from_direction(&n);
                row.elevation_deg[i] = el.to_degrees();
                row.azimuth_deg[i] = az.to_degrees();
            }
            states.push(row);
        }
        Item::Reference(h, r) => {
            tally.on_reference(h, r);
            see(&mut timing, "generator", h);
            let d = &r.diag;
            let deg16 = |v: &[f64; MAX_UAVS]| v.map(f64::to_degrees);
            refs.push(RefRow {
                t: h.tick as f64 * dt,
                p: r.position,
                rpy_deg: r.rpy.map(f64::to_degrees),
                anchor0: r.anchor[0],
                velocity: r.velocity,
                angular_velocity: r.angular_velocity,
                human: d.human_velocity,
                obstacle: d.obstacle_velocity,
                dib: d.dib_velocity,
                human_angular: d.human_angular_velocity,
                dib_angular: d.dib_angular_velocity,
                ratio_trn: d.dib_ratio_trn,
                ratio_rot: d.dib_ratio_rot,
                elevation_des_deg: deg16(&d.elevation_des),
                elevation_ref_deg: deg16(&d.elevation_ref),
                azimuth_des_deg: deg16(&d.azimuth_des),
                azimuth_ref_deg: deg16(&d.azimuth_ref),
            });
        }
        Item::Command(h, c) => {
            tally.on_command(h, c);
            see(&mut timing, "haptic", h);
            cmds.push(CmdRow {
                t: h.tick as f64 * dt,
                velocity: c.velocity,
                rpy_rate: c.rpy_rate,
                elevation_rate: c.elevation_rate,
                feedback: c.feedback_force_world,
            });
        }
        Item::Actuation(h, a) => {
            tally.on_actuation(h, a);
            see(&mut timing, "controller", h);
            acts.push(ActRow {
                t: h.tick as f64 * dt,
                tension_ref: a.tension_ref,
                wrench_ref: a.wrench_ref,
                feasible: a.tension_feasible != 0,
                holding: a.holding != 0,
            });
        }
        Item::Stats(p, _, st) => tally.on_stats(p, st),
        Item::Floor(f) => {
            floor.record_ns(f.lateness_ns);
            timing.floor_us.push(f.lateness_ns as f64 / 1e3);
        }
    });
    for t in timing.processes.values_mut() {
        t.finish();
    }
    let (stats, samples) = tally.finish();
    let ended = head
        .metadata
        .get(recording::META_END)
        .and_then(|e| e.get("ended"))
        .cloned()
        .unwrap_or_else(|| "truncated".into());
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let outcome = &tally.outcome;
    let report = report::to_json(&ReportInput {
        cfg: &cfg,
        scenario: &cfg.scenario,
        mode: &mode,
        duration_s: outcome.last_time_s - outcome.first_time_s.unwrap_or(0.0),
        uavs: cfg.uavs(),
        stats: &stats,
        machine_floor: floor.percentiles_us(),
        outcome,
        infeasible_tensions: tally.infeasible,
        samples_seen: &samples,
        meta,
        ended: &ended,
        recording: contents.summary_json(&file),
        // The launcher's restart log lies beside the recording in the session's directory.
        faults: tally.faults.json(&acts_outcome::restarts::Restarts::read(
            path.parent().unwrap_or(Path::new(".")),
        )),
        tick_wall_us: tally.tick_wall_us(),
        network: acts_outcome::report::network(path.parent().unwrap_or(Path::new("."))),
    });
    Ok(Loaded {
        count: m,
        cfg,
        report,
        contents,
        states,
        refs,
        cmds,
        acts,
        timing,
    })
}

fn cfg_timing(cfg: &Config, process: &str) -> f64 {
    let p = &cfg.processes;
    match process {
        "haptic" => p.haptic.period_us,
        "generator" => p.generator.period_us,
        "controller" => p.controller.period_us,
        _ => p.plant.period_us,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timer_phase_is_found_across_the_wrap() {
        // Releases every 1 ms at phase 0.9 ms; responses 20..60 us, one of 300 us: publishes
        // fall on both sides of the 1 ms boundary.
        let mut t = ProcTiming {
            period_us: 1000.0,
            timer: true,
            ..Default::default()
        };
        let resp = [20, 35, 60, 300, 25, 40];
        for (k, r) in resp.iter().enumerate() {
            let h = Header {
                publish_ns: 5_000_000 + k as u64 * 1_000_000 + 900_000 + r * 1000,
                ..Default::default()
            };
            t.see(&h, None);
        }
        t.finish();
        // The smallest response defines the phase: responses are relative to it.
        let got: Vec<f64> = t.response_us.clone();
        let want: Vec<f64> = resp.iter().map(|r| (*r - 20) as f64).collect();
        assert_eq!(got, want);
        assert_eq!(t.interval_us.len(), 5);
        assert!((t.interval_us[0] - 1015.0).abs() < 1e-9);
    }

    #[test]
    fn triggered_response_is_publish_minus_trigger_publish() {
        let mut t = ProcTiming::default();
        let mut h = Header {
            publish_ns: 2_000_000,
            input_count: 2,
            ..Default::default()
        };
        h.inputs[1].publish_ns = 1_950_000;
        t.see(&h, Some(1));
        assert_eq!(t.response_us, vec![50.0]);
        // An unused input slot gives nothing (no stamp to measure from).
        t.see(&h, Some(3));
        assert_eq!(t.response_us.len(), 1);
    }
}
