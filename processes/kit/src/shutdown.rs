//! One shutdown path: Ctrl-C and SIGTERM set a flag that every loop polls.
//! iceoryx2's own signal handling is disabled on our nodes so that this is the only one.

use crate::KitError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

#[derive(Clone, Debug)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// Installs the handler on first use (ctrlc's `termination` feature covers SIGTERM); later
    /// calls in the same process share it.
    pub fn install() -> Result<Self, KitError> {
        if let Some(f) = FLAG.get() {
            return Ok(Self(f.clone()));
        }
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        ctrlc::set_handler(move || f.store(true, Ordering::SeqCst))
            .map_err(|e| KitError::Signals(e.to_string()))?;
        Ok(Self(FLAG.get_or_init(|| flag).clone()))
    }

    /// A flag no signal sets, for tests.
    pub fn manual() -> Self {
        Self(Arc::new(AtomicBool::new(false)))
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst)
    }
}
