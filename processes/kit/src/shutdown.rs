//! One shutdown path: Ctrl-C and SIGTERM set a flag that every loop polls.
//! iceoryx2's own signal handling is disabled on our nodes so that this is the only one.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Clone, Debug)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// Installs the handler (once per process; ctrlc's `termination` feature covers SIGTERM).
    pub fn install() -> Result<Self, String> {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        ctrlc::set_handler(move || f.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot install the Ctrl-C/SIGTERM handler: {e}"))?;
        Ok(Self(flag))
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
