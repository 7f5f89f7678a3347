//! The model's integration tests, one binary (each file a module).

mod common;
mod kinematics;
mod payload;
mod polar;
mod rotations;
