//! The kit's error: what can stop a process before or outside its task's cycles.

use std::error::Error as StdError;

#[derive(Debug, thiserror::Error)]
pub enum KitError {
    #[error(transparent)]
    Config(#[from] acts_config::ConfigError),
    #[error("--duration {0}: must be a positive number of seconds")]
    Duration(f64),
    #[error("--session {0:?}: use 1-64 characters from [A-Za-z0-9_-]")]
    Session(String),
    /// An iceoryx2 operation failed; `what` names the port or service.
    #[error("{what}: {detail}")]
    Ipc { what: String, detail: String },
    /// Two builds of acts with different sample layouts met on one service: the type names
    /// carry the layout version (`acts::<Type>@v<N>`), so iceoryx2 refuses the connection.
    #[error(
        "service {service}: its peer was built from another acts revision (sample layout \
         version mismatch: {detail}); rebuild all processes from one revision and stop any \
         process of another build still running in this session"
    )]
    Layout { service: String, detail: String },
    #[error("{0}")]
    Barrier(String),
    #[error("topology: {0}")]
    Topology(String),
    #[error("cannot install the Ctrl-C/SIGTERM handler: {0}")]
    Signals(String),
    /// The task failed to build or hit a fatal fault.
    #[error("{process}: {source}")]
    Task {
        process: &'static str,
        source: Box<dyn StdError + Send + Sync>,
    },
}

impl KitError {
    pub fn ipc(what: impl Into<String>, e: impl std::fmt::Debug) -> Self {
        Self::Ipc {
            what: what.into(),
            detail: format!("{e:?}"),
        }
    }

    pub fn task(process: &'static str, e: impl StdError + Send + Sync + 'static) -> Self {
        Self::Task {
            process,
            source: Box::new(e),
        }
    }
}
