//! The plant's integration tests, one binary (each file a module: one link, not ten).

mod clearance;
mod common;
mod determinism;
mod disturbance;
mod failsafe;
mod noise;
mod pendulum;
mod slack;
mod statics;
mod thrust;
mod validation;
