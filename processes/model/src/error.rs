//! Error types: bad per-cycle input ([`ModelError`]) and bad construction parameters
//! ([`ParamError`], naming the field and the offending value).

/// Invalid input to a per-cycle model function.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// More cables than [`crate::MAX_CABLES`].
    #[error("{m} cables exceed the capacity {}", crate::MAX_CABLES)]
    TooManyCables {
        /// Number of cables requested.
        m: usize,
    },
    /// A per-cable slice does not have the common length `m`.
    #[error("`{what}` has {found} entries, expected {expected}")]
    LengthMismatch {
        /// Name of the slice.
        what: &'static str,
        /// The common length `m`.
        expected: usize,
        /// Its actual length.
        found: usize,
    },
    /// Anchor and attachment point coincide: the cable direction is undefined.
    #[error("cable {index} has zero length: direction undefined")]
    DegenerateCable {
        /// Cable index.
        index: usize,
    },
    /// A cable direction is not a unit vector.
    #[error("cable direction {index} has norm {norm}, expected 1")]
    NotUnitDirection {
        /// Cable index.
        index: usize,
        /// Its norm.
        norm: f64,
    },
}

/// A construction parameter out of its valid range.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("invalid parameter `{field}` = {value}")]
pub struct ParamError {
    /// Name of the parameter (e.g. `"mass"`, `"inertia_com.eigenvalue"`).
    pub field: &'static str,
    /// The offending value.
    pub value: f64,
}

impl ParamError {
    /// Error for `field` holding `value`.
    pub fn new(field: &'static str, value: f64) -> Self {
        Self { field, value }
    }
}
