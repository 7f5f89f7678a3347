//! The monitor: collects every process's statistics and the plant's ground truth, measures the
//! machine floor, records the session and serves its live view, and writes the session report.
//! Not a real-time process: it is the only one that does file or socket I/O.
//!
//! The recording's layout, codec and reader are `acts_recording`'s; the tally, outcome and report
//! are `acts_outcome`'s (shared with `acts-report`).
//!
//! - [`recorder`]: writes the recording and serves the live view (Foxglove SDK).
//! - [`scene`]: the 3D scene of a state.
//! - [`run`]: the monitor process's session loop.

mod error;
pub mod recorder;
pub mod run;
pub mod scene;

pub use error::MonitorError;
