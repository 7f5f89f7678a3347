//! The recording's time series as CSV (`acts-report --csv`), for a user's own plots: one row
//! per plant state, reference, operator command and actuation, in the units of
//! [`crate::data`]. Only the formation's `m` cables get columns. Rows with the same `t` are of
//! one tick: `tension_n_i` (state.csv) is what the simulated cable held, `tension_ref_n_i`
//! (actuation.csv) what the controller asked of it for the next step.

use crate::ReportError;
use crate::data::Loaded;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn cols(out: &mut String, name: &str, n: usize) {
    for i in 0..n {
        let _ = write!(out, ",{name}{i}");
    }
}

fn vals(out: &mut String, v: &[f64]) {
    for x in v {
        let _ = write!(out, ",{x}");
    }
}

fn opt(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

/// Writes `dir/state.csv`, `dir/reference.csv`, `dir/command.csv` and `dir/actuation.csv`.
pub fn write(l: &Loaded, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::io(dir, e))?;
    let m = l.cfg.uavs();
    let mut files = Vec::new();
    let mut emit = |name: &str, text: String| -> Result<(), ReportError> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| ReportError::io(&p, e))?;
        files.push(p);
        Ok(())
    };

    let mut s = String::from("t,x,y,z,roll_deg,pitch_deg,yaw_deg");
    cols(&mut s, "tension_n_", m);
    cols(&mut s, "elevation_deg_", m);
    cols(&mut s, "azimuth_deg_", m);
    s.push_str(",clearance_payload_m,clearance_cable_m,clearance_uav_m\n");
    for r in &l.states {
        let _ = write!(s, "{}", r.t);
        vals(&mut s, &r.p);
        vals(&mut s, &r.rpy_deg);
        vals(&mut s, &r.tension[..m]);
        vals(&mut s, &r.elevation_deg[..m]);
        vals(&mut s, &r.azimuth_deg[..m]);
        vals(&mut s, &r.clearance.map(opt));
        s.push('\n');
    }
    emit("state.csv", s)?;

    let mut s = String::from(
        "t,x,y,z,roll_deg,pitch_deg,yaw_deg,vx,vy,vz,human_x,human_y,human_z,\
         obstacle_x,obstacle_y,obstacle_z,dib_x,dib_y,dib_z,ratio_trn,ratio_rot",
    );
    cols(&mut s, "elevation_des_deg_", m);
    cols(&mut s, "elevation_ref_deg_", m);
    cols(&mut s, "azimuth_des_deg_", m);
    cols(&mut s, "azimuth_ref_deg_", m);
    s.push('\n');
    for r in &l.refs {
        let _ = write!(s, "{}", r.t);
        for v in [&r.p, &r.rpy_deg, &r.velocity, &r.human, &r.obstacle, &r.dib] {
            vals(&mut s, v);
        }
        vals(&mut s, &[r.ratio_trn, r.ratio_rot]);
        vals(&mut s, &r.elevation_des_deg[..m]);
        vals(&mut s, &r.elevation_ref_deg[..m]);
        vals(&mut s, &r.azimuth_des_deg[..m]);
        vals(&mut s, &r.azimuth_ref_deg[..m]);
        s.push('\n');
    }
    emit("reference.csv", s)?;

    let mut s = String::from(
        "t,vx,vy,vz,roll_rate,pitch_rate,yaw_rate,elevation_rate,feedback_x,feedback_y,feedback_z\n",
    );
    for r in &l.cmds {
        let _ = write!(s, "{}", r.t);
        vals(&mut s, &r.velocity);
        vals(&mut s, &r.rpy_rate);
        vals(&mut s, &[r.elevation_rate]);
        vals(&mut s, &r.feedback);
        s.push('\n');
    }
    emit("command.csv", s)?;

    let mut s = String::from("t");
    cols(&mut s, "tension_ref_n_", m);
    s.push_str(",force_x,force_y,force_z,moment_x,moment_y,moment_z,tension_feasible,holding\n");
    for r in &l.acts {
        let _ = write!(s, "{}", r.t);
        vals(&mut s, &r.tension_ref[..m]);
        vals(&mut s, &r.wrench_ref);
        let _ = writeln!(s, ",{},{}", r.feasible as u8, r.holding as u8);
    }
    emit("actuation.csv", s)?;
    Ok(files)
}
