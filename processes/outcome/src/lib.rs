//! How a session went, computed the same way live (the monitor) and afterwards from a recording
//! (`acts-report`): the per-tick tally of every sample, the outcome against the scenario's
//! marks, and the report.
//!
//! - [`session`]: the tally of every sample by tick, and what the report is computed from.
//! - [`outcome`]: tracking errors, clearance, tensions, DIB time, disturbances, the goal.
//! - [`faults`]: silent services and held processes, with the payload and cables meanwhile.
//! - [`restarts`]: the launcher's restart log, read back for the report.
//! - [`marks`]: the scenario's marks judged against the outcome (`outcome.verdict`).
//! - [`report`]: `report.json` and `report.txt`.
//! - [`geometry`]: the system's bodies in world coordinates from a state (scene and figures).

pub mod faults;
pub mod geometry;
pub mod marks;
pub mod outcome;
pub mod report;
pub mod restarts;
pub mod session;
