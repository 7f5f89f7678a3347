//! The monitor: collects every process's statistics and the plant's ground truth, measures the
//! machine floor and writes the session report. Not a real-time process.

pub mod outcome;
pub mod report;
