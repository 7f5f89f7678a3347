//! Cross-process wake-ups: one futex word per service, in one page of shared memory per session.
//!
//! A publisher adds one to its service's word after each send and wakes the word's waiters
//! (`FUTEX_WAKE`). A reader takes the word's value ([`Word::arm`]) before it looks at its
//! subscriber and, when nothing new came, sleeps while the word still holds that value
//! (`FUTEX_WAIT` with a timeout). A send between the look and the sleep has changed the word,
//! so the sleep returns at once: no wake-up is lost. Services map to words by a hash of their
//! name; two services that share a word only wake each other's readers for nothing (a reader
//! looks, finds nothing and sleeps again).
//!
//! Each word's line also counts the readers asleep on it: a publisher makes the `FUTEX_WAKE`
//! system call only when one is (a reader that spins, or is busy, costs the publisher nothing).
//! The count and the word are both sequentially consistent, so a reader that counts itself
//! and then finds the word unchanged is seen by a publisher that changes the word and then
//! reads the count.
//!
//! Announcing ([`Word::announce`]): in lockstep on two CPUs a process, once its own output is
//! out, tells the reader of its successor's output (the process after next, on this CPU) that
//! a sample is on the way; that reader, woken, spins on the word ([`Word::spin`]) while the
//! successor works on the other CPU, so the hand-off that follows costs no system call and no
//! context switch on the chain's path.
//!
//! Why not iceoryx2's event service: its Unix-datagram socket costs a `sendto` (an skb
//! allocated and charged), a `ppoll` and a `recvfrom` per hand-off, about twice a futex's
//! wake and wait on a VM (`cargo bench -p acts-kit --bench ring`, docs/measurements.md).
//!
//! The page is `/dev/shm/acts_<session>_wake`: it carries the session prefix, so it goes with
//! the session's other entries ([`crate::ipc::remove_session_entries`]).

use crate::KitError;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

/// How long [`Word::spin`] polls between two yields of the CPU: longer than most steps, so
/// that a spin for a sample on its way rarely makes the system call.
const SPIN_YIELD: Duration = Duration::from_micros(50);

/// Words in the page, one per 64-byte line (no two words share a cache line).
const WORDS: usize = 1024;
const LINE: usize = 64;
const PAGE_BYTES: usize = WORDS * LINE;

/// The session's page of wake words, mapped shared.
pub struct WakePage {
    base: std::ptr::NonNull<u8>,
}

// SAFETY: the mapping is shared memory that is only ever accessed through atomics.
unsafe impl Send for WakePage {}
// SAFETY: as above; every access is an atomic operation.
unsafe impl Sync for WakePage {}

impl WakePage {
    /// Path of the page of `session` (its iceoryx2 prefix plus `wake`).
    pub fn path(session: &str) -> std::path::PathBuf {
        std::path::PathBuf::from(format!(
            "/dev/shm/{}wake",
            crate::ipc::session_prefix(session)
        ))
    }

    /// Opens the session's page, creating it when this process is the first.
    pub fn open(session: &str) -> Result<Arc<Self>, KitError> {
        let path = Self::path(session);
        let what = || format!("wake page {}", path.display());
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| KitError::ipc(what(), e))?;
        // Every opener sets the same length: concurrent openers agree, a zero page stays zero.
        if file.metadata().map_err(|e| KitError::ipc(what(), e))?.len() < PAGE_BYTES as u64 {
            file.set_len(PAGE_BYTES as u64)
                .map_err(|e| KitError::ipc(what(), e))?;
        }
        let fd = std::os::fd::AsRawFd::as_raw_fd(&file);
        // SAFETY: maps PAGE_BYTES of a file at least that long, shared and read-write; the
        // mapping outlives the file descriptor and is unmapped in Drop.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                PAGE_BYTES,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                fd,
                0,
            )
        };
        if base == libc::MAP_FAILED {
            return Err(KitError::ipc(what(), std::io::Error::last_os_error()));
        }
        let base = std::ptr::NonNull::new(base.cast::<u8>())
            .ok_or_else(|| KitError::ipc(what(), "mmap returned null"))?;
        Ok(Arc::new(Self { base }))
    }

    /// The word of `service`.
    pub fn word(self: &Arc<Self>, service: &str) -> Word {
        Word {
            page: Arc::clone(self),
            offset: slot(service) * LINE,
        }
    }
}

impl Drop for WakePage {
    fn drop(&mut self) {
        // SAFETY: unmaps exactly the mapping made in `open`; no Word outlives its page (each
        // holds an Arc to it).
        unsafe { libc::munmap(self.base.as_ptr().cast(), PAGE_BYTES) };
    }
}

/// FNV-1a of the service name, folded onto the page's words.
fn slot(service: &str) -> usize {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in service.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    (h % WORDS as u64) as usize
}

/// One service's wake word.
pub struct Word {
    page: Arc<WakePage>,
    offset: usize,
}

impl Word {
    fn atomic(&self) -> &AtomicU32 {
        // SAFETY: offset < PAGE_BYTES and a multiple of 64, so the word is inside the mapping
        // and aligned; the mapping lives as long as `page`.
        unsafe { &*self.page.base.as_ptr().add(self.offset).cast::<AtomicU32>() }
    }

    /// The count of readers asleep on the word, in the word's line.
    fn sleepers(&self) -> &AtomicU32 {
        // SAFETY: offset + 4 is inside the same 64-byte line of the mapping, aligned to 4.
        unsafe {
            &*self
                .page
                .base
                .as_ptr()
                .add(self.offset + 4)
                .cast::<AtomicU32>()
        }
    }

    fn futex_wake(&self) {
        if self.sleepers().load(Ordering::SeqCst) == 0 {
            return;
        }
        // SAFETY: FUTEX_WAKE on an aligned u32 of a shared mapping.
        unsafe {
            libc::syscall(
                libc::SYS_futex,
                self.atomic().as_ptr(),
                libc::FUTEX_WAKE,
                i32::MAX,
            )
        };
    }

    /// The word's value now: take it before looking for a sample, sleep on it after.
    pub fn arm(&self) -> u32 {
        self.atomic().load(Ordering::SeqCst)
    }

    /// Sleeps up to `timeout` while the word still holds `armed`. Returns early on a wake-up
    /// (a new sample or an announcement), on a changed word and on a signal; the caller looks
    /// again in every case.
    pub fn wait(&self, armed: u32, timeout: Duration) -> std::io::Result<()> {
        let ts = libc::timespec {
            tv_sec: timeout.as_secs() as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        self.sleepers().fetch_add(1, Ordering::SeqCst);
        // SAFETY: FUTEX_WAIT on an aligned u32 of a shared mapping (not PRIVATE: other
        // processes wake it), with a valid relative timeout. It returns at once when the word
        // no longer holds `armed` (a publisher changed it before it could see this sleeper).
        let rc = unsafe {
            libc::syscall(
                libc::SYS_futex,
                self.atomic().as_ptr(),
                libc::FUTEX_WAIT,
                armed,
                &ts as *const libc::timespec,
            )
        };
        let e = std::io::Error::last_os_error();
        self.sleepers().fetch_sub(1, Ordering::SeqCst);
        if rc == 0 {
            return Ok(());
        }
        match e.raw_os_error() {
            Some(libc::EAGAIN) | Some(libc::ETIMEDOUT) | Some(libc::EINTR) => Ok(()),
            _ => Err(e),
        }
    }

    /// Spins up to `limit` while the word still holds `armed`; true when it changed. For a
    /// reader that was told a sample is on the way ([`Word::announce`]) and has a CPU of its
    /// own: the sample is seen within a cache line's transfer, with no system call. Every
    /// [`SPIN_YIELD`] it yields the CPU to whatever else is runnable there: an announcement
    /// that came late (its sender was preempted) wakes a reader for a sample that waits on
    /// a process of this very CPU.
    pub fn spin(&self, armed: u32, limit: Duration) -> bool {
        let start = std::time::Instant::now();
        let mut next_yield = SPIN_YIELD;
        loop {
            // Read the clock once in 64 polls: a poll is a load, the clock ~20 ns.
            for _ in 0..64 {
                if self.atomic().load(Ordering::SeqCst) != armed {
                    return true;
                }
                std::hint::spin_loop();
            }
            let spun = start.elapsed();
            if spun >= limit {
                return false;
            }
            if spun >= next_yield {
                next_yield = spun + SPIN_YIELD;
                std::thread::yield_now();
            }
        }
    }

    /// Marks a new sample and wakes every reader sleeping on the word.
    pub fn wake(&self) {
        self.atomic().fetch_add(1, Ordering::SeqCst);
        self.futex_wake();
    }

    /// Wakes the word's sleeping readers without a new sample: one is coming (lockstep, at the
    /// start of the publisher's cycle), so a reader can spin for it instead of sleeping.
    pub fn announce(&self) {
        self.futex_wake();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wake_between_the_look_and_the_sleep_is_not_lost() {
        let session = format!("waketest{}", std::process::id());
        let page = WakePage::open(&session).unwrap();
        let (reader, writer) = (page.word("acts/x"), page.word("acts/x"));
        let armed = reader.arm();
        writer.wake();
        let t0 = std::time::Instant::now();
        reader.wait(armed, Duration::from_secs(5)).unwrap();
        // The word changed after it was armed: the wait returns at once, not after 5 s.
        assert!(t0.elapsed() < Duration::from_secs(4));
        drop((reader, writer, page));
        let _ = std::fs::remove_file(WakePage::path(&session));
    }

    #[test]
    fn a_sleeper_is_woken_by_another_thread() {
        let session = format!("waketest2{}", std::process::id());
        let page = WakePage::open(&session).unwrap();
        let reader = page.word("acts/y");
        let writer = page.word("acts/y");
        let armed = reader.arm();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            writer.wake();
        });
        let t0 = std::time::Instant::now();
        while reader.arm() == armed && t0.elapsed() < Duration::from_secs(5) {
            reader.wait(armed, Duration::from_secs(5)).unwrap();
        }
        assert_ne!(reader.arm(), armed, "the writer's wake changed the word");
        assert!(
            t0.elapsed() < Duration::from_secs(4),
            "woken, not timed out"
        );
        t.join().unwrap();
        drop((reader, page));
        let _ = std::fs::remove_file(WakePage::path(&session));
    }

    #[test]
    fn an_announcement_wakes_a_sleeper_that_then_spins_for_the_sample() {
        let session = format!("waketest3{}", std::process::id());
        let page = WakePage::open(&session).unwrap();
        let reader = page.word("acts/z");
        let writer = page.word("acts/z");
        let armed = reader.arm();
        let t = std::thread::spawn(move || {
            // Announce once the reader sleeps (an announcement to no sleeper is dropped).
            let t0 = std::time::Instant::now();
            while writer.sleepers().load(Ordering::SeqCst) == 0 && t0.elapsed().as_secs() < 5 {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(Duration::from_millis(20));
            writer.announce();
            std::thread::sleep(Duration::from_secs(2));
            writer.wake();
        });
        reader.wait(armed, Duration::from_secs(10)).unwrap();
        // Woken with no sample yet: by the announcement, 2 s before the sample.
        assert_eq!(
            reader.arm(),
            armed,
            "woken by the sample, not the announcement"
        );
        assert!(
            reader.spin(armed, Duration::from_secs(10)),
            "the sample came"
        );
        assert_eq!(reader.sleepers().load(Ordering::SeqCst), 0);
        t.join().unwrap();
        drop((reader, page));
        let _ = std::fs::remove_file(WakePage::path(&session));
    }

    #[test]
    fn a_spin_without_a_sample_gives_up_at_its_limit() {
        let session = format!("waketest4{}", std::process::id());
        let page = WakePage::open(&session).unwrap();
        let w = page.word("acts/w");
        let t0 = std::time::Instant::now();
        assert!(!w.spin(w.arm(), Duration::from_millis(5)));
        assert!(t0.elapsed() >= Duration::from_millis(5));
        drop((w, page));
        let _ = std::fs::remove_file(WakePage::path(&session));
    }

    #[test]
    fn the_chains_services_have_words_of_their_own() {
        use acts_shm_types::topology::SERVICES;
        let slots: std::collections::BTreeSet<_> = SERVICES.iter().map(|s| slot(s.name)).collect();
        assert_eq!(slots.len(), SERVICES.len());
    }
}
