//! The figures of a session, drawn from its recording (see `data`):
//!
//! | file | paper | what |
//! |---|---|---|
//! | `latency.png` | - | release -> publish per process beside the machine floor; chain latency |
//! | `jitter.png` | - | interval between publishes per process (realtime: deviation from the period) |
//! | `inputs_translation.png` | Fig. 11 | user, obstacle, total, DIB and reference velocities, DIB ratio, elevation command, formation angles |
//! | `inputs_rotation.png` | Fig. 15 | user rates, DIB ratio, DIB output, reference angular velocity, formation angles |
//! | `tracking.png` | Figs. 12, 16 | payload and UAV 1 actual (solid) vs reference (dashed), UAV attitudes |
//! | `feedback.png` | Figs. 13, 17 | force feedback, clearance to obstacles, cable tensions with bounds |
//! | `disturbances.png` | Fig. 19 | forces, payload and most tilted UAV (only with disturbances) |
//! | `formation.png` | Fig. 20 | cable azimuth and elevation, actual vs desired |
//! | `scene_top.png` | Figs. 10, 14 | top views of the scene at four instants |
//!
//! Time series shade the DIB-active intervals (light red between dashed lines) and, in the
//! disturbance figures, the phases D1-D4 (grey), as the paper does.

use crate::data::{CmdRow, Loaded, RefRow, StateRow};
use crate::plot::{
    Area, Bands, FONT, HistSet, Line, Panel, R, XYZ, err, hist_panel, palette, save, time_panel,
};
use acts_config::Obstacle;
use plotters::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

const AXES: [&str; 3] = ["x", "y", "z"];
const RPY: [&str; 3] = ["roll", "pitch", "yaw"];

fn pts<T>(rows: &[T], f: impl Fn(&T) -> (f64, f64)) -> Vec<(f64, f64)> {
    rows.iter().map(f).collect()
}

fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)]
}

fn intervals(v: &Value) -> Vec<(f64, f64)> {
    v.as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p[0].as_f64()?, p[1].as_f64()?)))
        .collect()
}

struct Ctx<'a> {
    l: &'a Loaded,
    x: (f64, f64),
    dib: Vec<(f64, f64)>,
    phases: Vec<(f64, f64)>,
}

impl Ctx<'_> {
    fn bands(&self) -> Bands<'_> {
        Bands {
            dib: &self.dib,
            phases: &[],
        }
    }
    fn bands_phases(&self) -> Bands<'_> {
        Bands {
            dib: &self.dib,
            phases: &self.phases,
        }
    }
    fn m(&self) -> usize {
        self.l.count
    }
}

/// Three lines x, y, z of `f`.
fn xyz<T>(
    rows: &[T],
    t: impl Fn(&T) -> f64,
    f: impl Fn(&T) -> [f64; 3],
    names: [&str; 3],
) -> Vec<Line> {
    (0..3)
        .map(|k| Line::new(names[k], pts(rows, |r| (t(r), f(r)[k])), XYZ[k]))
        .collect()
}

fn st_t(r: &StateRow) -> f64 {
    r.t
}
fn ref_t(r: &RefRow) -> f64 {
    r.t
}
fn cmd_t(r: &CmdRow) -> f64 {
    r.t
}

/// Keeps an angle continuous around its desired value (deg): azimuths near 180 deg
/// otherwise jump between +180 and -180.
fn near(a: f64, around: f64) -> f64 {
    around + (a - around + 180.0).rem_euclid(360.0) - 180.0
}

/// Draws every figure into `dir`; returns the files written.
pub fn all(l: &Loaded, dir: &Path) -> R<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let x = match (l.states.first(), l.states.last()) {
        (Some(a), Some(b)) if b.t > a.t => (a.t, b.t),
        _ => (0.0, 1.0),
    };
    let o = &l.report["outcome"];
    let phases = o["disturbances"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p["start_s"].as_f64()?, p["end_s"].as_f64()?)))
        .collect();
    let c = Ctx {
        l,
        x,
        dib: intervals(&o["dib_intervals_s"]),
        phases,
    };
    let mut out = Vec::new();
    let mut emit = |name: &str, f: &dyn Fn(&Path) -> R<()>| -> R<()> {
        let p = dir.join(name);
        f(&p).map_err(|e| format!("{name}: {e}"))?;
        out.push(p);
        Ok(())
    };
    emit("latency.png", &|p| latency(&c, p))?;
    emit("jitter.png", &|p| jitter(&c, p))?;
    emit("inputs_translation.png", &|p| inputs_translation(&c, p))?;
    emit("inputs_rotation.png", &|p| inputs_rotation(&c, p))?;
    emit("tracking.png", &|p| tracking(&c, p))?;
    emit("feedback.png", &|p| feedback(&c, p))?;
    if l.cfg.disturbances.any() {
        emit("disturbances.png", &|p| disturbances(&c, p))?;
    }
    emit("formation.png", &|p| formation(&c, p))?;
    emit("scene_top.png", &|p| scene_top(&c, p))?;
    Ok(out)
}

fn title(c: &Ctx, what: &str) -> String {
    let r = &c.l.report;
    format!(
        "{what} - {} ({}), {:.1} s, seed {}",
        r["scenario"].as_str().unwrap_or("?"),
        r["mode"].as_str().unwrap_or("?"),
        r["duration_s"].as_f64().unwrap_or(0.0),
        r["meta"]["seed"]
    )
}

fn grid<'a>(area: &Area<'a>, rows: usize, cols: usize) -> Vec<Area<'a>> {
    area.split_evenly((rows, cols))
}

fn latency(c: &Ctx, path: &Path) -> R<()> {
    let t = &c.l.timing;
    let r = &c.l.report;
    let floor = HistSet {
        label: "machine floor (bare 1 kHz timer)".into(),
        values: &t.floor_us,
        color: RGBColor(110, 110, 110),
        filled: false,
    };
    save(
        path,
        (1800, 1000),
        &title(c, "Latency per process"),
        |root| {
            let areas = grid(root, 2, 3);
            for (k, p) in acts_shm_types::topology::process_names().iter().enumerate() {
                let pt = &t.processes[*p];
                let v = &pt.response_us;
                let how = if pt.timer {
                    "timer release"
                } else {
                    "trigger input"
                };
                let s = &r["processes"][p];
                let mut marks = Vec::new();
                if let Some(x) = s["wake_lateness_us"]["p99"].as_f64() {
                    marks.push((
                        x,
                        RGBColor(255, 127, 14),
                        format!("wake lateness p99 {x:.1} us"),
                    ));
                }
                if let Some(x) = s["compute_us"]["p99"].as_f64() {
                    marks.push((x, RGBColor(214, 39, 40), format!("compute p99 {x:.1} us")));
                }
                hist_panel(
                    &areas[k],
                    &format!(
                        "{p} ({how} -> publish stamp): p50 {:.1} / p99 {:.1} us, {} cycles",
                        percentile(v, 0.5),
                        percentile(v, 0.99),
                        v.len()
                    ),
                    "us",
                    &[
                        HistSet {
                            label: format!("{p} release -> publish"),
                            values: v,
                            color: palette(k),
                            filled: true,
                        },
                        HistSet {
                            ..floor_ref(&floor)
                        },
                    ],
                    &marks,
                )?;
            }
            let ch = &t.chain_us;
            hist_panel(
                &areas[4],
                &format!(
                    "chain: operator command -> plant state, p50 {:.1} / p99 {:.1} us ({})",
                    percentile(ch, 0.5),
                    percentile(ch, 0.99),
                    ch.len()
                ),
                "us",
                &[
                    HistSet {
                        label: "chain latency".into(),
                        values: ch,
                        color: RGBColor(148, 103, 189),
                        filled: true,
                    },
                    floor_ref(&floor),
                ],
                &[],
            )?;
            let f = &r["machine_floor_us"];
            hist_panel(
                &areas[5],
                &format!(
                    "machine floor: wake-up lateness, p50 {:.1} / p99 {:.1} us",
                    f["p50"].as_f64().unwrap_or(0.0),
                    f["p99"].as_f64().unwrap_or(0.0)
                ),
                "us",
                &[HistSet {
                    label: "bare 1 kHz timer".into(),
                    values: &t.floor_us,
                    color: RGBColor(110, 110, 110),
                    filled: true,
                }],
                &[],
            )
        },
    )
}

fn floor_ref<'a>(f: &HistSet<'a>) -> HistSet<'a> {
    HistSet {
        label: f.label.clone(),
        values: f.values,
        color: f.color,
        filled: false,
    }
}

fn jitter(c: &Ctx, path: &Path) -> R<()> {
    let t = &c.l.timing;
    let realtime = t.mode == "realtime";
    save(
        path,
        (1600, 950),
        &title(c, "Publish intervals per process"),
        |root| {
            let areas = grid(root, 2, 2);
            for (k, p) in acts_shm_types::topology::process_names().iter().enumerate() {
                let pt = &t.processes[*p];
                let v: Vec<f64> = if realtime {
                    pt.interval_us
                        .iter()
                        .map(|x| (x - pt.period_us).abs())
                        .collect()
                } else {
                    pt.interval_us.clone()
                };
                let (label, what) = if realtime {
                    ("|interval - period|", "jitter")
                } else {
                    ("interval (lockstep: one tick)", "interval")
                };
                let mut sets = vec![HistSet {
                    label: format!("{p} {label}"),
                    values: &v,
                    color: palette(k),
                    filled: true,
                }];
                if realtime {
                    sets.push(HistSet {
                        label: "machine floor lateness".into(),
                        values: &t.floor_us,
                        color: RGBColor(110, 110, 110),
                        filled: false,
                    });
                }
                hist_panel(
                    &areas[k],
                    &format!(
                        "{p}: {what} p50 {:.1} / p99 {:.1} us, period {:.0} us",
                        percentile(&v, 0.5),
                        percentile(&v, 0.99),
                        pt.period_us
                    ),
                    "us",
                    &sets,
                    &[],
                )?;
            }
            Ok(())
        },
    )
}

fn formation_panels(c: &Ctx, elevation: bool, letter: &str) -> Panel {
    let l = c.l;
    let m = c.m();
    let mut p = if elevation {
        Panel::new(
            &format!("({letter}) elevation: desired (dashed), reference"),
            "deg",
        )
    } else {
        Panel::new(
            &format!("({letter}) azimuth: desired (dashed), reference"),
            "deg",
        )
    };
    for i in 0..m {
        let des = |r: &RefRow| {
            if elevation {
                r.elevation_des_deg[i]
            } else {
                r.azimuth_des_deg[i]
            }
        };
        let rf = |r: &RefRow| {
            if elevation {
                r.elevation_ref_deg[i]
            } else {
                near(r.azimuth_ref_deg[i], r.azimuth_des_deg[i])
            }
        };
        p.lines
            .push(Line::new("", pts(&l.refs, |r| (r.t, rf(r))), palette(i)));
        p.lines
            .push(Line::new("", pts(&l.refs, |r| (r.t, des(r))), BLACK).dashed());
    }
    p
}

fn inputs_translation(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    save(
        path,
        (1800, 1300),
        &title(c, "Inputs, translation (Fig. 11)"),
        |root| {
            let a = grid(root, 3, 3);
            let mut ps = Vec::new();
            let mut p = Panel::new("(a) user input p_dot_hmn", "m/s");
            p.lines = xyz(&l.cmds, cmd_t, |r| r.velocity, AXES);
            ps.push(p);
            let mut p = Panel::new("(b) obstacle avoidance p_dot_obs", "m/s");
            p.lines = xyz(&l.refs, ref_t, |r| r.obstacle, AXES);
            ps.push(p);
            let mut p = Panel::new("(c) total input p_dot_hmn + p_dot_obs", "m/s");
            p.lines = xyz(
                &l.refs,
                ref_t,
                |r| [0, 1, 2].map(|k| r.human[k] + r.obstacle[k]),
                AXES,
            );
            ps.push(p);
            let mut p = Panel::new("(d) DIB ratio f(d, N_ref) / f(d, N_des)", "-");
            p.lines.push(Line::new(
                "ratio",
                pts(&l.refs, |r| (r.t, r.ratio_trn)),
                XYZ[2],
            ));
            let eps = l.cfg.generator.eps_trn;
            p.hlines.push((eps, XYZ[0], format!("eps_trn = {eps}")));
            ps.push(p);
            let mut p = Panel::new("(e) DIB output p_dot_DIB", "m/s");
            p.lines = xyz(&l.refs, ref_t, |r| r.dib, AXES);
            ps.push(p);
            let mut p = Panel::new("(f) reference velocity p_dot_ref", "m/s");
            p.lines = xyz(&l.refs, ref_t, |r| r.velocity, AXES);
            ps.push(p);
            let mut p = Panel::new("(g) elevation command eta_dot_hmn", "rad/s");
            p.lines.push(Line::new(
                "",
                pts(&l.cmds, |r| (r.t, r.elevation_rate)),
                XYZ[2],
            ));
            ps.push(p);
            ps.push(formation_panels(c, true, "h"));
            ps.push(formation_panels(c, false, "i"));
            for (area, p) in a.iter().zip(&ps) {
                time_panel(area, p, c.x, c.bands())?;
            }
            Ok(())
        },
    )
}

fn inputs_rotation(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    save(
        path,
        (1800, 950),
        &title(c, "Inputs, rotation (Fig. 15)"),
        |root| {
            let a = grid(root, 2, 3);
            let mut ps = Vec::new();
            let mut p = Panel::new("(a) user input v_dot_hmn", "rad/s");
            p.lines = xyz(&l.cmds, cmd_t, |r| r.rpy_rate, RPY);
            ps.push(p);
            let mut p = Panel::new("(b) DIB ratio tau(d, N_ref) / tau(d, N_des)", "-");
            p.lines.push(Line::new(
                "ratio",
                pts(&l.refs, |r| (r.t, r.ratio_rot)),
                XYZ[2],
            ));
            let eps = l.cfg.generator.eps_rot;
            p.hlines.push((eps, XYZ[0], format!("eps_rot = {eps}")));
            ps.push(p);
            let mut p = Panel::new("(c) DIB output (angular)", "rad/s");
            p.lines = xyz(&l.refs, ref_t, |r| r.dib_angular, AXES);
            ps.push(p);
            let mut p = Panel::new("(d) reference angular velocity omega_ref", "rad/s");
            p.lines = xyz(&l.refs, ref_t, |r| r.angular_velocity, AXES);
            ps.push(p);
            ps.push(formation_panels(c, true, "e"));
            ps.push(formation_panels(c, false, "f"));
            for (area, p) in a.iter().zip(&ps) {
                time_panel(area, p, c.x, c.bands())?;
            }
            Ok(())
        },
    )
}

/// Actual (solid) and reference (dashed) of three components.
fn actual_vs_ref(
    title: &str,
    y: &str,
    l: &Loaded,
    actual: impl Fn(&StateRow) -> [f64; 3],
    reference: impl Fn(&RefRow) -> [f64; 3],
    names: [&str; 3],
) -> Panel {
    let mut p = Panel::new(title, y);
    for k in 0..3 {
        p.lines.push(Line::new(
            names[k],
            pts(&l.states, |r| (r.t, actual(r)[k])),
            XYZ[k],
        ));
        p.lines
            .push(Line::new("", pts(&l.refs, |r| (r.t, reference(r)[k])), XYZ[k]).dashed());
    }
    p
}

fn tracking(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    let m = c.m();
    save(
        path,
        (1800, 950),
        &title(c, "Tracking (Figs. 12, 16)"),
        |root| {
            let a = grid(root, 2, 3);
            let mut ps = vec![
                actual_vs_ref(
                    "(a) payload position: actual, reference (dashed)",
                    "m",
                    l,
                    |r| r.p,
                    |r| r.p,
                    AXES,
                ),
                actual_vs_ref(
                    "(b) payload orientation: actual, reference (dashed)",
                    "deg",
                    l,
                    |r| r.rpy_deg,
                    |r| r.rpy_deg,
                    RPY,
                ),
                actual_vs_ref(
                    "(c) UAV 1 anchor: actual, reference chi_ref (dashed)",
                    "m",
                    l,
                    |r| r.anchor[0],
                    |r| r.anchor0,
                    AXES,
                ),
            ];
            for (k, name) in RPY.iter().enumerate() {
                let mut p = Panel::new(
                    &format!("({}) {name} of the UAVs", ["d", "e", "f"][k]),
                    "deg",
                );
                for i in 0..m {
                    p.lines.push(Line::new(
                        "",
                        pts(&l.states, |r| (r.t, r.uav_rpy_deg[i][k])),
                        palette(i),
                    ));
                }
                ps.push(p);
            }
            for (area, p) in a.iter().zip(&ps) {
                time_panel(area, p, c.x, c.bands())?;
            }
            Ok(())
        },
    )
}

fn feedback(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    let m = c.m();
    let cfg = &l.cfg;
    save(
        path,
        (1800, 600),
        &title(c, "Feedback, clearance, tensions (Figs. 13, 17)"),
        |root| {
            let a = grid(root, 1, 3);
            let mut f = Panel::new("(a) force feedback (world axes)", "N");
            f.lines = xyz(&l.cmds, cmd_t, |r| r.feedback, AXES);
            let mut d = Panel::new("(b) minimum distance to the obstacles", "m");
            for (k, name) in ["payload", "cables", "UAVs"].iter().enumerate() {
                let v: Vec<(f64, f64)> = l
                    .states
                    .iter()
                    .filter_map(|r| r.clearance[k].map(|x| (r.t, x)))
                    .collect();
                if !v.is_empty() {
                    d.lines.push(Line::new(name, v, palette(k)));
                }
            }
            if d.lines.is_empty() {
                d.note = Some("no obstacles in this scenario".into());
            }
            let mut t = Panel::new("(c) cable tensions (ground truth)", "N");
            for i in 0..m {
                t.lines.push(Line::new(
                    "",
                    // Tick 0 is before the first physics step: no tension solved yet.
                    pts(&l.states[1.min(l.states.len())..], |r| (r.t, r.tension[i])),
                    palette(i),
                ));
            }
            t.hlines.push((
                cfg.limits.tension_min,
                BLACK,
                format!(
                    "bounds {} / {} N",
                    cfg.limits.tension_min, cfg.limits.tension_max
                ),
            ));
            t.hlines
                .push((cfg.limits.tension_max, BLACK, String::new()));
            for (area, p) in a.iter().zip([&f, &d, &t]) {
                time_panel(area, p, c.x, c.bands())?;
            }
            Ok(())
        },
    )
}

/// The UAV with the largest roll and pitch deviation from its initial attitude (Fig. 19).
fn most_tilted(l: &Loaded) -> usize {
    let Some(first) = l.states.first() else {
        return 0;
    };
    (0..l.count)
        .max_by(|&i, &j| {
            let dev = |i: usize| {
                l.states
                    .iter()
                    .map(|r| {
                        (r.uav_rpy_deg[i][0] - first.uav_rpy_deg[i][0]).abs()
                            + (r.uav_rpy_deg[i][1] - first.uav_rpy_deg[i][1]).abs()
                    })
                    .fold(0.0, f64::max)
            };
            dev(i).total_cmp(&dev(j))
        })
        .unwrap_or(0)
}

fn disturbances(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    let k = most_tilted(l);
    let n = k + 1;
    save(
        path,
        (1800, 950),
        &title(c, "Disturbances D1-D4 (Fig. 19)"),
        |root| {
            let a = grid(root, 2, 3);
            let mut ps = Vec::new();
            let mut p = Panel::new("(a) force on the payload", "N");
            p.lines = xyz(&l.states, st_t, |r| r.dist_payload, AXES);
            ps.push(p);
            let mut p = Panel::new("(b) payload position", "m");
            p.lines = xyz(&l.states, st_t, |r| r.p, AXES);
            ps.push(p);
            let mut p = Panel::new("(c) payload orientation", "deg");
            p.lines = xyz(&l.states, st_t, |r| r.rpy_deg, RPY);
            ps.push(p);
            let mut p = Panel::new(&format!("(d) force on UAV {n} (most tilted)"), "N");
            p.lines = xyz(&l.states, st_t, |r| r.dist_uav[k], AXES);
            ps.push(p);
            let mut p = Panel::new(&format!("(e) UAV {n} position"), "m");
            p.lines = xyz(&l.states, st_t, |r| r.uav_p[k], AXES);
            ps.push(p);
            let mut p = Panel::new(&format!("(f) UAV {n} orientation"), "deg");
            p.lines = xyz(&l.states, st_t, |r| r.uav_rpy_deg[k], RPY);
            ps.push(p);
            for (area, p) in a.iter().zip(&ps) {
                time_panel(area, p, c.x, c.bands_phases())?;
            }
            Ok(())
        },
    )
}

fn formation(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    let m = c.m();
    let f = &l.cfg.system.formation;
    save(
        path,
        (1800, 650),
        &title(c, "Formation angles (Fig. 20)"),
        |root| {
            let a = grid(root, 1, 2);
            for (area, elevation) in a.iter().zip([false, true]) {
                let mut p = if elevation {
                    Panel::new("(b) cable elevation: actual, desired (dashed)", "deg")
                } else {
                    Panel::new("(a) cable azimuth: actual, desired (dashed)", "deg")
                };
                for i in 0..m {
                    let des_cfg = if elevation {
                        f.elevation_of(i).to_degrees()
                    } else {
                        f.azimuth_of(i).to_degrees()
                    };
                    // The generator's desired angles when it reports them, else the config's.
                    let des = |r: &RefRow| {
                        let v = if elevation {
                            r.elevation_des_deg[i]
                        } else {
                            r.azimuth_des_deg[i]
                        };
                        if l.refs
                            .iter()
                            .all(|r| r.elevation_des_deg[i] == 0.0 && r.azimuth_des_deg[i] == 0.0)
                        {
                            des_cfg
                        } else {
                            v
                        }
                    };
                    p.lines.push(Line::new(
                        "",
                        pts(&l.states, |r| {
                            let v = if elevation {
                                r.elevation_deg[i]
                            } else {
                                near(r.azimuth_deg[i], des_cfg)
                            };
                            (r.t, v)
                        }),
                        palette(i),
                    ));
                    p.lines.push(
                        Line::new(
                            "",
                            pts(&l.refs, |r| {
                                let d = des(r);
                                (r.t, if elevation { d } else { near(d, des_cfg) })
                            }),
                            BLACK,
                        )
                        .dashed(),
                    );
                }
                time_panel(area, &p, c.x, c.bands_phases())?;
            }
            Ok(())
        },
    )
}

/// Instants of the four top views (Figs. 10, 14): the start, the first DIB activation (else a
/// third in), the closest approach between the DIB's release and the operator's "open" (the
/// squeezed formation passing the obstacles; else two thirds in) and the goal
/// (else the end); with disturbances the middle of D1, D2 and D4 after the start (the snapshots
/// of Fig. 18). The closest approach is the payload's if it comes within the potential's reach
/// (`delta_max`: passing over the beam of 5.1.1), else the cables' and UAVs' (the columns of
/// 5.1.2).
fn instants(c: &Ctx) -> [f64; 4] {
    let (a, b) = c.x;
    let mid = |i: usize| c.phases.get(i).map(|p| 0.5 * (p.0 + p.1));
    if let (Some(d1), Some(d2), Some(d4)) = (mid(0), mid(1), mid(3))
        && d4 <= b
    {
        return [a, d1, d2, d4];
    }
    let l = c.l;
    let dib = c
        .dib
        .first()
        .map_or(a + (b - a) / 3.0, |d| 0.5 * (d.0 + d.1));
    let released = c.dib.first().map_or(a, |d| d.1);
    let goal = l.report["outcome"]["time_to_goal_s"].as_f64().unwrap_or(b);
    let opened = l
        .cmds
        .iter()
        .find(|r| r.t > released && r.elevation_rate < 0.0)
        .map_or(goal, |r| r.t);
    let closest_of = |shapes: std::ops::Range<usize>| {
        l.states
            .iter()
            .filter(|r| r.t > released && r.t <= opened)
            .filter_map(|r| {
                let m = r.clearance[shapes.clone()]
                    .iter()
                    .flatten()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                m.is_finite().then_some((r.t, m))
            })
            .min_by(|x, y| x.1.total_cmp(&y.1))
    };
    let closest = closest_of(0..1)
        .filter(|&(_, d)| d < l.cfg.generator.delta_max)
        .or_else(|| closest_of(1..3))
        .map_or(a + 2.0 * (b - a) / 3.0, |(t, _)| t);
    let mut t = [a, dib, closest, goal];
    t.sort_by(f64::total_cmp);
    t
}

fn circle(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..=32)
        .map(|k| {
            let a = k as f64 / 32.0 * std::f64::consts::TAU;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

fn scene_top(c: &Ctx, path: &Path) -> R<()> {
    let l = c.l;
    let geo = acts_outcome::geometry::Geometry::from_config(&l.cfg);
    let ts = instants(c);
    let rows: Vec<&StateRow> = ts
        .iter()
        .filter_map(|t| {
            let k = l.states.partition_point(|r| r.t < *t);
            l.states.get(k.min(l.states.len().saturating_sub(1)))
        })
        .collect();
    // One square extent for all four views: bodies, obstacles and goal.
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut grow = |x: f64, y: f64, r: f64| {
        x0 = x0.min(x - r);
        x1 = x1.max(x + r);
        y0 = y0.min(y - r);
        y1 = y1.max(y + r);
    };
    for r in &rows {
        grow(r.p[0], r.p[1], 0.5);
        for i in 0..l.count {
            grow(r.uav_p[i][0], r.uav_p[i][1], geo.uav_radius);
        }
    }
    for o in &l.cfg.obstacles {
        match o {
            Obstacle::Cuboid {
                center,
                half_extents,
                ..
            } => grow(center[0], center[1], half_extents[0].max(half_extents[1])),
            Obstacle::Sphere { center, radius } => grow(center[0], center[1], *radius),
            Obstacle::Capsule { a, b, radius } => {
                grow(a[0], a[1], *radius);
                grow(b[0], b[1], *radius);
            }
            Obstacle::TriMesh { vertices, .. } => {
                for v in vertices {
                    grow(v[0], v[1], 0.0);
                }
            }
        }
    }
    if let Some(g) = l.cfg.goal.position {
        grow(
            g[0],
            g[1],
            l.cfg.goal.half_extents[0].max(l.cfg.goal.half_extents[1]),
        );
    }
    let pad = 0.3;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let half = 0.5 * (x1 - x0).max(y1 - y0) + pad;
    save(
        path,
        (1400, 1400),
        &title(c, "Top view (Figs. 10, 14)"),
        |root| {
            let areas = grid(root, 2, 2);
            for (area, r) in areas.iter().zip(&rows) {
                top_view(area, c, &geo, r, (cx, cy, half))?;
            }
            Ok(())
        },
    )
}

fn top_view(
    area: &Area,
    c: &Ctx,
    geo: &acts_outcome::geometry::Geometry,
    r: &StateRow,
    (cx, cy, half): (f64, f64, f64),
) -> R<()> {
    let l = c.l;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("t = {:.2} s", r.t), (FONT, 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 12))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(err)?;
    let brown = RGBColor(140, 90, 50);
    for o in &l.cfg.obstacles {
        match o {
            Obstacle::Cuboid {
                center,
                half_extents,
                yaw_deg,
            } => {
                let (s, co) = yaw_deg.to_radians().sin_cos();
                let (hx, hy) = (half_extents[0], half_extents[1]);
                let pts: Vec<(f64, f64)> = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
                    .iter()
                    .map(|(x, y)| (center[0] + co * x - s * y, center[1] + s * x + co * y))
                    .collect();
                chart
                    .draw_series([Polygon::new(pts, brown.mix(0.8).filled())])
                    .map_err(err)?;
            }
            Obstacle::Sphere { center, radius } => {
                chart
                    .draw_series([Polygon::new(
                        circle((center[0], center[1]), *radius),
                        brown.mix(0.8).filled(),
                    )])
                    .map_err(err)?;
            }
            Obstacle::Capsule { a, b, radius } => {
                for p in [a, b] {
                    chart
                        .draw_series([Polygon::new(
                            circle((p[0], p[1]), *radius),
                            brown.mix(0.8).filled(),
                        )])
                        .map_err(err)?;
                }
                let d = nalgebra::Vector2::new(b[0] - a[0], b[1] - a[1]);
                let n = if d.norm() > 1e-9 {
                    nalgebra::Vector2::new(-d.y, d.x).normalize() * *radius
                } else {
                    nalgebra::Vector2::zeros()
                };
                let q = [
                    (a[0] + n.x, a[1] + n.y),
                    (b[0] + n.x, b[1] + n.y),
                    (b[0] - n.x, b[1] - n.y),
                    (a[0] - n.x, a[1] - n.y),
                ];
                chart
                    .draw_series([Polygon::new(q.to_vec(), brown.mix(0.8).filled())])
                    .map_err(err)?;
            }
            Obstacle::TriMesh { vertices, indices } => {
                // Each triangle seen from above (a vertical wall projects to a segment).
                let tris = indices.iter().filter_map(|t| {
                    let v = t.map(|i| vertices.get(i as usize));
                    let [a, b, c] = [v[0]?, v[1]?, v[2]?];
                    Some(vec![(a[0], a[1]), (b[0], b[1]), (c[0], c[1]), (a[0], a[1])])
                });
                for t in tris {
                    chart
                        .draw_series([
                            Polygon::new(t.clone(), brown.mix(0.5).filled()).into_dyn(),
                            PathElement::new(t, brown.stroke_width(2)).into_dyn(),
                        ])
                        .map_err(err)?;
                }
            }
        }
    }
    if let Some(g) = l.cfg.goal.position {
        let h = l.cfg.goal.half_extents;
        chart
            .draw_series([Rectangle::new(
                [(g[0] - h[0], g[1] - h[1]), (g[0] + h[0], g[1] + h[1])],
                RGBColor(255, 0, 255).mix(0.25).filled(),
            )])
            .map_err(err)?;
    }
    // Payload (yellow) at its true pose.
    let q = acts_outcome::geometry::quat(&r.q);
    let fp = geo.payload_footprint(&nalgebra::Vector3::from(r.p), &q);
    chart
        .draw_series([Polygon::new(fp.to_vec(), RGBColor(255, 215, 0).filled())])
        .map_err(err)?;
    let mut outline = fp.to_vec();
    outline.push(fp[0]);
    chart
        .draw_series([PathElement::new(outline, BLACK.stroke_width(1))])
        .map_err(err)?;
    for i in 0..l.count {
        let (b, a) = (r.attachment[i], r.anchor[i]);
        chart
            .draw_series([PathElement::new(
                vec![(b[0], b[1]), (a[0], a[1])],
                RGBColor(220, 30, 30).stroke_width(2),
            )])
            .map_err(err)?;
        let u = r.uav_p[i];
        chart
            .draw_series([PathElement::new(
                circle((u[0], u[1]), geo.uav_radius),
                RGBColor(60, 60, 60).stroke_width(1),
            )])
            .map_err(err)?;
        chart
            .draw_series([Circle::new((u[0], u[1]), 4, RGBColor(30, 30, 30).filled())])
            .map_err(err)?;
        chart
            .draw_series([Text::new(
                format!("{}", i + 1),
                (u[0] + 0.6 * geo.uav_radius, u[1] + 0.6 * geo.uav_radius),
                (FONT, 12),
            )])
            .map_err(err)?;
    }
    // Disturbances (cyan, 0.1 m per N as in the 3D scene).
    let mut arrows = vec![(r.p, r.dist_payload)];
    arrows.extend((0..l.count).map(|i| (r.uav_p[i], r.dist_uav[i])));
    for (at, f) in arrows {
        if f[0].hypot(f[1]) > 1e-3 {
            chart
                .draw_series([PathElement::new(
                    vec![(at[0], at[1]), (at[0] + 0.1 * f[0], at[1] + 0.1 * f[1])],
                    RGBColor(0, 200, 220).stroke_width(3),
                )])
                .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn azimuth_stays_continuous_around_its_desired_value() {
        assert!((near(-179.0, 180.0) - 181.0).abs() < 1e-12);
        assert!((near(179.0, 180.0) - 179.0).abs() < 1e-12);
        assert!((near(10.0, 0.0) - 10.0).abs() < 1e-12);
        assert!((near(350.0, 0.0) + 10.0).abs() < 1e-12);
    }

    #[test]
    fn percentile_of_a_ramp() {
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }
}
