//! The per-cycle heartbeat (realtime): every `finish` writes pid, cycles and the end of the
//! cycle, without a heap allocation (a counting global allocator, in its own test binary); the
//! last cycle's beat says so, and a reader (the launcher's side) sees the newest one.

use acts_kit::alloc_count::{CountingAllocator, allocations_during};
use acts_kit::cycle::{Cycle, CycleLoop, Outcome, Pacing};
use acts_kit::stats::CycleRecorder;
use acts_kit::{Mode, Session};
use acts_shm_types::topology::STATS_PREFIX;
use acts_shm_types::{CycleStats, HEARTBEAT_LAST};
use std::time::Duration;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn cycle(index: u64) -> Cycle {
    let now = acts_kit::clock::now_ns();
    Cycle {
        index,
        release_ns: now,
        wake_ns: now,
        wake_cpu_ns: Some(acts_kit::clock::thread_cpu_ns()),
        end: false,
    }
}

#[test]
fn every_cycle_beats_without_allocating() {
    // The counter works: a Vec allocates.
    assert_eq!(
        allocations_during(|| drop(std::hint::black_box(vec![1u8; 8]))).1,
        1
    );
    let id = format!("kit-heartbeat-{}", std::process::id());
    {
        let s = Session::open(&id, "beat", Mode::Realtime).unwrap();
        // The launcher's side: it creates the board first and polls it.
        let watch = s.heartbeat_reader("beat", std::process::id()).unwrap();
        assert_eq!(watch.read().pid, 0, "nothing written yet");
        let stats = s
            .publish::<CycleStats>(&format!("{STATS_PREFIX}beat"), 0)
            .unwrap();
        let recorder = CycleRecorder::new("beat", 1000.0, 1000.0);
        let mut lp = CycleLoop::new(
            Pacing::Timer {
                period_ns: 1_000_000,
                phase_ns: 0,
                spin_ns: 0,
            },
            Vec::new(),
            recorder,
            stats,
            acts_kit::shutdown::Shutdown::manual(),
            // Statistics every cycle: the snapshot path counts too.
            Duration::from_secs(3600),
        )
        .heartbeat(s.heartbeat_writer("beat").unwrap());

        // Warm-up: connections, the first loans.
        for i in 0..100 {
            let c = cycle(i);
            lp.recorder.cycles = i + 1;
            lp.finish(&c, Outcome::new(false, false));
        }
        let first = watch.read();
        assert_eq!(first.pid, std::process::id());
        assert_eq!(first.flags & HEARTBEAT_LAST, 0);

        let mut n = 100;
        let (_, allocations) = allocations_during(|| {
            for _ in 0..5000 {
                let c = cycle(n);
                lp.finish(&c, Outcome::new(false, false));
                n += 1;
            }
        });
        assert_eq!(allocations, 0, "the cycle's heartbeat allocated");

        let beat = watch.read();
        assert!(beat.cycles >= first.cycles, "{beat:?}");
        assert!(beat.last_cycle_ns > first.last_cycle_ns);

        // The last cycle says so; closing adds no second one.
        let c = cycle(n);
        lp.finish(
            &c,
            Outcome {
                last: true,
                ..Outcome::new(false, false)
            },
        );
        lp.close();
        let last = watch.read();
        assert_ne!(last.flags & HEARTBEAT_LAST, 0);
    }
    acts_kit::ipc::remove_session_entries(&id);
}
