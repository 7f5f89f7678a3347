//! acts-report: the report and the figures of a session from its recording alone.
//!
//! [`data::load`] reads `session.mcap` (the mcap crate) and feeds the monitor's own session
//! tally, outcome and report code, so `report.json` equals the monitor's for a complete
//! recording; [`figures::all`] draws `figures/*.png` with plotters; [`evaluate`] prints the
//! table of `scripts/evaluate.sh`.

pub mod csv;
pub mod data;
mod error;
pub mod evaluate;
pub mod faults;
mod figures;
mod plot;

pub use error::ReportError;

use std::path::{Path, PathBuf};

/// What [`run`] wrote.
pub struct Written {
    pub report_json: PathBuf,
    pub report_txt: PathBuf,
    pub figures: Vec<PathBuf>,
    /// The time series as CSV (`series/*.csv`), when asked for.
    pub series: Vec<PathBuf>,
    pub complete: bool,
    /// Why reading stopped early, if it did.
    pub error: Option<String>,
}

/// Regenerates `out/report.json`, `out/report.txt` and `out/figures/*.png` from `recording`.
pub fn run(recording: &Path, out: &Path) -> Result<Written, ReportError> {
    run_with(recording, out, false)
}

/// [`run`], and with `csv` the time series in `out/series/*.csv` too.
pub fn run_with(recording: &Path, out: &Path, csv: bool) -> Result<Written, ReportError> {
    let mut l = data::load(recording)?;
    // Nothing decoded (another sample layout, a damaged head): no report to make.
    if l.states.is_empty()
        && let Some(e) = l.contents.error.take()
    {
        return Err(ReportError::Unreadable {
            path: recording.into(),
            source: e,
        });
    }
    std::fs::create_dir_all(out).map_err(|e| ReportError::io(out, e))?;
    let report_json = out.join("report.json");
    let report_txt = out.join("report.txt");
    let text = serde_json::to_string_pretty(&l.report)?;
    std::fs::write(&report_json, text).map_err(|e| ReportError::io(&report_json, e))?;
    std::fs::write(&report_txt, acts_outcome::report::to_text(&l.report))
        .map_err(|e| ReportError::io(&report_txt, e))?;
    let figures = figures::all(&l, &out.join("figures")).map_err(ReportError::Figure)?;
    let series = if csv {
        csv::write(&l, &out.join("series"))?
    } else {
        Vec::new()
    };
    Ok(Written {
        series,
        report_json,
        report_txt,
        figures,
        complete: l.contents.complete(),
        error: l.contents.error.as_ref().map(ToString::to_string),
    })
}
