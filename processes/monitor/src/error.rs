//! The monitor's error: what stops it before, during or after a session.

use acts_kit::KitError;

#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    #[error(transparent)]
    Kit(#[from] KitError),
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// The recording or the live view could not be opened or written.
    #[error("{what}: {detail}")]
    Recording { what: String, detail: String },
    #[error("the machine floor thread panicked")]
    FloorPanicked,
    #[error("report as JSON: {0}")]
    Json(#[from] serde_json::Error),
}

impl MonitorError {
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            what: what.into(),
            source,
        }
    }

    pub fn recording(what: impl Into<String>, detail: impl std::fmt::Display) -> Self {
        Self::Recording {
            what: what.into(),
            detail: detail.to_string(),
        }
    }
}
