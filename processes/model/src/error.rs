//! Error types: bad per-cycle input ([`ModelError`]) and bad construction parameters
//! ([`ParamError`], naming the field and the offending value).

use std::fmt;

/// Invalid input to a per-cycle model function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// More cables than [`crate::MAX_CABLES`].
    TooManyCables {
        /// Number of cables requested.
        m: usize,
    },
    /// A per-cable slice does not have the common length `m`.
    LengthMismatch {
        /// Name of the slice.
        what: &'static str,
        /// The common length `m`.
        expected: usize,
        /// Its actual length.
        found: usize,
    },
    /// Anchor and attachment point coincide: the cable direction is undefined.
    DegenerateCable {
        /// Cable index.
        index: usize,
    },
    /// A cable direction is not a unit vector.
    NotUnitDirection {
        /// Cable index.
        index: usize,
        /// Its norm.
        norm: f64,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooManyCables { m } => {
                write!(f, "{m} cables exceed the capacity {}", crate::MAX_CABLES)
            }
            Self::LengthMismatch {
                what,
                expected,
                found,
            } => write!(f, "`{what}` has {found} entries, expected {expected}"),
            Self::DegenerateCable { index } => {
                write!(f, "cable {index} has zero length: direction undefined")
            }
            Self::NotUnitDirection { index, norm } => {
                write!(f, "cable direction {index} has norm {norm}, expected 1")
            }
        }
    }
}

impl std::error::Error for ModelError {}

/// A construction parameter out of its valid range.
#[derive(Debug, Clone, Copy, PartialEq)]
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

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid parameter `{}` = {}", self.field, self.value)
    }
}

impl std::error::Error for ParamError {}
