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

    /// Whether a shutdown is requested now or within `d`: ctrlc sets the flag from its own
    /// thread, so a system call that a SIGTERM interrupted in this one can fail before the flag
    /// is set. For an error path only (it sleeps).
    pub fn requested_within(&self, d: std::time::Duration) -> bool {
        let until = std::time::Instant::now() + d;
        loop {
            if self.requested() {
                return true;
            }
            if std::time::Instant::now() >= until {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_from_another_thread_is_seen_within_the_wait() {
        let s = Shutdown::manual();
        assert!(!s.requested_within(std::time::Duration::from_millis(5)));
        let t = {
            let s = s.clone();
            std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(20));
                s.request();
            })
        };
        assert!(s.requested_within(std::time::Duration::from_secs(10)));
        t.join().unwrap();
    }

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
