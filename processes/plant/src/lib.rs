//! Physics plant of acts (paper, section 5): an independent multibody simulation of a rigid box
//! payload carried by m <= 16 quadrotors on inextensible cables that can go slack, built on
//! rapier3d-f64 0.36. It does not reuse the controller's model equations.
//!
//! - [`Plant`]: the simulation; [`Plant::step`] with [`Actuation`] (thrust along body +z,
//!   body torque) and [`ExternalForces`]; ground truth [`PlantState`]; [`Plant::measure`] adds
//!   sensor noise ([`sensor`]); [`Plant::clearance`] gives distances to [`Obstacle`]s.
//! - [`disturbance`]: the disturbance schedule of section 5.2 (pure).
//!
//! Conventions (paper, section 3): SI units, world z up, gravity -g e3; payload angular velocity
//! in the world frame, UAV angular velocity in the body frame; cable tension t_i >= 0 pulls the
//! payload along +n_i (from attachment B_i to anchor A_i) and the UAV along -n_i.

mod cable;
mod check;
mod conv;
pub mod disturbance;
pub mod error;
pub mod failsafe;
pub mod inputs;
pub mod obstacles;
pub mod params;
mod plant;
pub mod sensor;
pub mod setup;
pub mod state;

pub use acts_model::{Obstacle, ObstacleError};
pub use acts_shm_types::MAX_UAVS;
pub use disturbance::{DisturbanceSchedule, Event, PaperScheduleParams, Profile, Quantity, Target};
pub use error::{InputChannel, PlantError, StepError};
pub use inputs::{Actuation, ExternalForces, UavCommand};
pub use obstacles::{Clearance, ObstacleSet};
pub use params::{CableParams, G, PayloadParams, PlantParams, SolverParams, UavParams};
pub use plant::{Plant, PlantCounters};
pub use sensor::{Sensor, SensorParams};
pub use state::{
    CableState, InitialState, MeasuredState, PayloadState, PlantState, UavInitial, UavState,
};
pub mod task;
