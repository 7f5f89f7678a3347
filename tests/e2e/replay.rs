//! End-to-end: a recorded session re-run from its recording alone reproduces it.

use acts_tests::*;

/// The ground truth of the last plant state in a recording.
fn last_truth(recording: &std::path::Path) -> acts_shm_types::SystemState {
    let bytes = std::fs::read(recording).unwrap();
    let mut last = None;
    let c = acts_recording::read(&bytes, |item| {
        if let acts_recording::Item::State(_, s) = item {
            last = Some(s.truth);
        }
    });
    assert!(c.error.is_none(), "{:?}", c.error);
    last.expect("no plant state recorded")
}

#[test]
fn replay_reproduces_a_session_with_the_virtual_operator() {
    let _g = lockstep();
    // The operator's first push, the DIB and the shrink happen in the first 12 s.
    let cfg = repo().join("config/passage.toml");
    let a_dir = out_dir("replay_original");
    let a = session(&cfg, "lockstep", Some(12.0), &a_dir);
    assert!(num(&a, "outcome.dib_active_s") > 0.0, "{}", a["outcome"]);
    let b_dir = out_dir("replay_rerun");
    let rec = a_dir.join("session.mcap");
    let o = launch(&[
        "--replay",
        rec.to_str().unwrap(),
        "--out",
        b_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let b = report(&b_dir);
    assert_eq!(b["meta"]["driver"], "replay");
    assert_eq!(a["outcome"], b["outcome"]);
    // Same states to the last bit.
    assert_eq!(last_truth(&rec), last_truth(&b_dir.join("session.mcap")));
}
