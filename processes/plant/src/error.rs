//! Errors of the plant: construction errors name the offending field and value; per-step
//! errors are `Copy` (no allocation in `step`) and name the input channel and the UAV.

use core::fmt;

use acts_model::ObstacleError;

/// Error found while building a plant, a sensor, an obstacle set or a disturbance schedule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A parameter is out of range or not finite.
    #[error("invalid parameter `{field}` = {value}: must be {requirement}")]
    InvalidParam {
        /// Dotted path of the field, e.g. `uav.inertia.x` or `cables[3].length`.
        field: String,
        /// The rejected value, formatted.
        value: String,
        /// What the field must satisfy.
        requirement: &'static str,
    },
    /// The initial anchor distance of a cable exceeds its length by more than the tolerance.
    #[error(
        "cable {cable}: initial anchor distance {distance:.6} m exceeds its length {length:.6} m by more than 1 mm"
    )]
    CableOverstretched {
        /// Cable index (0-based).
        cable: usize,
        /// Initial distance |A_i - B_i| (m).
        distance: f64,
        /// Cable length rho_i (m).
        length: f64,
    },
    /// An index (UAV or cable) outside the active count m.
    #[error("{what} index {index} out of range (count {count})")]
    IndexOutOfRange {
        /// What was indexed.
        what: &'static str,
        /// The index given.
        index: usize,
        /// The active count.
        count: usize,
    },
}

impl PlantError {
    pub(crate) fn param(
        field: impl Into<String>,
        value: impl fmt::Debug,
        requirement: &'static str,
    ) -> Self {
        Self::InvalidParam {
            field: field.into(),
            value: format!("{value:?}"),
            requirement,
        }
    }
}

impl From<ObstacleError> for PlantError {
    /// The obstacle's field as `obstacles[i].field`.
    fn from(e: ObstacleError) -> Self {
        Self::InvalidParam {
            field: format!("obstacles[{}].{}", e.index, e.field),
            value: format!("{:?}", e.value),
            requirement: e.requirement,
        }
    }
}

/// Input channel of a rejected step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputChannel {
    /// Collective thrust of a UAV.
    Thrust,
    /// Body torque of a UAV.
    Torque,
    /// Disturbance force or torque on a UAV.
    UavForce,
    /// Disturbance force or torque on the payload.
    PayloadForce,
}

/// Error of one [`crate::Plant::step`]. No allocation; the state is unchanged when the input
/// was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A non-finite input (NaN or infinite). The step was not taken, the state is unchanged.
    #[error("non-finite {channel:?} input{}: step rejected", for_uav(.uav))]
    NonFiniteInput {
        /// Which input.
        channel: InputChannel,
        /// The UAV it belongs to (`None` for the payload force).
        uav: Option<usize>,
    },
    /// The simulation produced a non-finite state (rapier quarantined a body). The plant is
    /// unusable afterwards; rebuild it.
    #[error("simulation state became non-finite")]
    NonFiniteState,
}

fn for_uav(uav: &Option<usize>) -> String {
    uav.map(|i| format!(" for UAV {i}")).unwrap_or_default()
}
