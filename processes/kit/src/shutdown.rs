//! One shutdown path: Ctrl-C and SIGTERM set a flag that every loop polls.
//! iceoryx2's own signal handling is disabled on our nodes so that this is the only one.

use crate::KitError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
/// Serialises the first installs: two runners starting at once in one process (tests) would
/// both register, and ctrlc refuses the second ("handler already registered").
static INSTALLING: Mutex<()> = Mutex::new(());

#[derive(Clone, Debug)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    /// Installs the handler on first use (ctrlc's `termination` feature covers SIGTERM); later
    /// calls in the same process share it.
    pub fn install() -> Result<Self, KitError> {
        if let Some(f) = FLAG.get() {
            return Ok(Self(f.clone()));
        }
        let _one_at_a_time = INSTALLING.lock().unwrap_or_else(|e| e.into_inner());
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runners_starting_at_once_share_one_handler() {
        // Eight threads install at once: every one gets the same flag, none an error.
        let handles: Vec<_> = (0..8)
            .map(|_| std::thread::spawn(Shutdown::install))
            .collect();
        let flags: Vec<Shutdown> = handles
            .into_iter()
            .map(|h| h.join().unwrap().expect("install"))
            .collect();
        for f in &flags {
            assert!(Arc::ptr_eq(&f.0, &flags[0].0));
        }
    }
}
