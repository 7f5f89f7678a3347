//! The monitor: collects every process's statistics and the plant's ground truth, measures the
//! machine floor, records the session and serves its live view, and writes the session report.
//! Not a real-time process: it is the only one that does file or socket I/O.
//!
//! The recording's layout, codec and reader are `acts_recording`'s.
//!
//! - [`recorder`]: writes the recording and serves the live view (Foxglove SDK).
//! - [`scene`], [`geometry`]: the 3D scene of a state.
//! - [`session`], [`outcome`], [`report`]: what the report is computed from, and the report.
//! - [`run`]: the monitor process's session loop.
//! - [`marks`]: the scenario's marks judged against the outcome (`outcome.verdict`).

mod error;
pub mod geometry;
pub mod marks;
pub mod outcome;
pub mod recorder;
pub mod report;
pub mod run;
pub mod scene;
pub mod session;

pub use error::MonitorError;
