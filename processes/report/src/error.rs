//! What stops `acts-report` from reading a recording or writing its report and figures.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file holds no acts session (a piece the report needs is missing).
    #[error("{}: {what} (not an acts recording, or cut before it was written)", path.display())]
    NotAnActsRecording { path: PathBuf, what: String },
    #[error("recorded config: {0}")]
    Config(#[from] acts_config::ConfigError),
    /// Nothing could be decoded.
    #[error("{}: {source}", path.display())]
    Unreadable {
        path: PathBuf,
        #[source]
        source: acts_recording::ReadError,
    },
    #[error("report as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Drawing a figure failed (plotters' error, as text).
    #[error("figure: {0}")]
    Figure(String),
}

impl ReportError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
