//! Processes of a session start at once, each opening (or creating) the services it uses and
//! its ports on them: every reader must end up receiving from its publisher, whichever node
//! won each creation race and whatever order the ports came in. (The publisher stays until its
//! readers have the sample: one that leaves first takes its connections with it, and a reader
//! that had not yet attached gets nothing, which iceoryx2 logs as "Unable to establish
//! connection to new sender".)

use acts_kit::{Mode, Session};
use acts_shm_types::{CycleStats, Header};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Barrier};
use std::time::{Duration, Instant};

const SERVICES: [&str; 4] = [
    "acts/t/race/a",
    "acts/t/race/b",
    "acts/t/race/c",
    "acts/t/race/d",
];

#[test]
fn nodes_that_open_the_same_services_at_once_all_get_them_and_are_connected() {
    const NODES: usize = 6;
    for round in 0..8 {
        let id = format!("kit-race-{}-{round}", std::process::id());
        let go = Arc::new(Barrier::new(NODES));
        let done = Arc::new(AtomicUsize::new(0));
        let nodes: Vec<_> = (0..NODES)
            .map(|i| {
                let (id, go, done) = (id.clone(), go.clone(), done.clone());
                std::thread::spawn(move || -> u64 {
                    let s = Session::open(&id, &format!("p{i}"), Mode::Lockstep).unwrap();
                    // Each node takes the services in its own order, so that the creation
                    // races fall on every service.
                    let order = (0..SERVICES.len()).map(|k| SERVICES[(k + i) % SERVICES.len()]);
                    let until = Instant::now() + Duration::from_secs(10);
                    go.wait();
                    if i == 0 {
                        let mut outs: Vec<_> = order
                            .map(|svc| s.publish::<CycleStats>(svc, NODES - 1).unwrap())
                            .collect();
                        go.wait();
                        for out in &mut outs {
                            out.publish(Header::default(), |st| st.cycles = 1).unwrap();
                        }
                        while done.load(Ordering::Acquire) < NODES - 1 && Instant::now() < until {
                            std::thread::sleep(Duration::from_millis(1));
                        }
                        drop(outs);
                        0
                    } else {
                        let ins: Vec<_> = order
                            .map(|svc| s.subscribe::<CycleStats>(svc, 4).unwrap())
                            .collect();
                        go.wait();
                        // A reader on an orphan service, or one never connected, waits here
                        // in vain.
                        let mut got = 0;
                        while got < SERVICES.len() as u64 && Instant::now() < until {
                            for input in &ins {
                                input.drain(|st, _| got += st.cycles).unwrap();
                            }
                            std::thread::sleep(Duration::from_millis(1));
                        }
                        done.fetch_add(1, Ordering::AcqRel);
                        got
                    }
                })
            })
            .collect();
        let got: Vec<u64> = nodes.into_iter().map(|t| t.join().unwrap()).collect();
        // One sample per service reached every reader, exactly once.
        assert_eq!(
            got[1..],
            [SERVICES.len() as u64; NODES - 1],
            "round {round}"
        );
        acts_kit::ipc::remove_session_entries(&id);
    }
}

/// The launcher makes every service of the session before it starts a process: each one then
/// exists with the sample type its processes open it with, and outlives them.
#[test]
fn the_services_made_before_the_processes_are_the_ones_they_open_and_outlive_them() {
    use acts_shm_types::topology;
    use acts_shm_types::{Actuation, HapticCommand, PlantState, Reference};
    let id = format!("kit-services-{}", std::process::id());
    let launcher = Session::open(&id, "launch", Mode::Lockstep).unwrap();
    let services = launcher.create_services().unwrap();
    let exists = |name: &str| {
        <iceoryx2::prelude::ipc::Service as iceoryx2::service::Service>::does_exist(
            &name.try_into().unwrap(),
            launcher.node.config(),
            iceoryx2::prelude::MessagingPattern::PublishSubscribe,
        )
        .unwrap()
    };
    let stats: Vec<String> = topology::PROCESSES
        .iter()
        .map(|p| format!("{}{}", topology::STATS_PREFIX, p.name))
        .collect();
    let names: Vec<&str> = topology::SERVICES
        .iter()
        .map(|s| s.name)
        .chain(stats.iter().map(String::as_str))
        .collect();
    for n in &names {
        assert!(exists(n), "{n} was not made");
    }
    // A process opens them with its own types (a layout mismatch would fail here) and leaves.
    {
        let p = Session::open(&id, "plant", Mode::Lockstep).unwrap();
        let mut state = p
            .publish::<PlantState>(topology::PLANT_STATE.name, 1)
            .unwrap();
        let g = Session::open(&id, "generator", Mode::Lockstep).unwrap();
        let seen = g
            .subscribe::<PlantState>(topology::PLANT_STATE.name, 4)
            .unwrap();
        g.subscribe::<HapticCommand>(topology::HAPTIC_COMMAND.name, 4)
            .unwrap();
        g.publish::<Reference>(topology::REFERENCE.name, 1).unwrap();
        p.subscribe::<Actuation>(topology::ACTUATION.name, 4)
            .unwrap();
        state.publish(Default::default(), |_| {}).unwrap();
        assert_eq!(seen.drain(|_, _| {}).unwrap(), 1);
    }
    for n in &names {
        assert!(exists(n), "{n} went with the processes");
    }
    drop(services);
    for n in &names {
        assert!(!exists(n), "{n} outlived the launcher's hold");
    }
    drop(launcher);
    acts_kit::ipc::remove_session_entries(&id);
}
