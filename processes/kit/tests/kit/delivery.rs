//! What a lockstep publisher does with a reader that has not attached yet: iceoryx2 fills that
//! reader's queue, then skips it instead of waiting (the reader may never come). The kit counts
//! those samples ([`acts_kit::ipc::Output::short`]) and the reader's sequence shows the gap.

use acts_kit::{Mode, Session};
use acts_shm_types::{CycleStats, Header};

#[test]
fn a_reader_that_has_not_attached_misses_samples_once_its_queue_is_full_and_they_are_counted() {
    // On a thread: were iceoryx2 to wait for the unattached reader, this fails, not hangs.
    let (done, finished) = std::sync::mpsc::channel();
    let body = std::thread::spawn(move || {
        unattached_reader();
        let _ = done.send(());
    });
    match finished.recv_timeout(std::time::Duration::from_secs(30)) {
        Ok(()) => body.join().unwrap(),
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            std::panic::resume_unwind(body.join().unwrap_err())
        }
        Err(_) => panic!("the publisher waited 30 s for a reader that never attached"),
    }
}

fn unattached_reader() {
    let id = format!("kit-delivery-{}", std::process::id());
    let s = Session::open(&id, "harness", Mode::Lockstep).unwrap();
    // Both readers exist before the publisher, as the monitor's do before a late process's.
    let late = s.subscribe::<CycleStats>("acts/t/delivery", 1).unwrap();
    let live = s.subscribe::<CycleStats>("acts/t/delivery", 4).unwrap();
    let mut out = s.publish::<CycleStats>("acts/t/delivery", 2).unwrap();
    let mut live_seqs = Vec::new();
    let mut send = |out: &mut acts_kit::ipc::Output<CycleStats>, n: u64| {
        out.publish(Header::default(), |st| st.cycles = n).unwrap();
        live.drain(|_, h| live_seqs.push(h.seq)).unwrap();
    };
    // Sample 0 fills `late`'s queue of one; 1 and 2 find it full and unattached.
    for n in 0..3 {
        send(&mut out, n);
    }
    assert_eq!(out.short(), 2);
    // Once `late` looks (attaches) it has sample 0, and from then on it gets every sample.
    let mut late_seqs = Vec::new();
    late.drain(|_, h| late_seqs.push(h.seq)).unwrap();
    send(&mut out, 3);
    late.drain(|_, h| late_seqs.push(h.seq)).unwrap();
    assert_eq!(late_seqs, [0, 3]);
    assert_eq!(live_seqs, [0, 1, 2, 3]);
    assert_eq!(out.short(), 2);
    drop((out, late, live, s));
    acts_kit::ipc::remove_session_entries(&id);
}
