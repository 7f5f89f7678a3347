//! The session's topology: every service (name, sample type, publisher, readers) and every
//! process (inputs, output, pacing in both clock modes, launch order), in one table.
//!
//! The kit opens ports from it, the launcher starts processes in [`PROCESSES`] order and the
//! monitor subscribes to every service in [`SERVICES`]. Adding a process or a service means one
//! row here plus its task (see `docs/architecture.md`).
//!
//! Names are relative to the session: the session's isolation is the iceoryx2 prefix.

use crate::{Actuation, HapticCommand, PlantState, Reference};
use iceoryx2::prelude::ZeroCopySend;

/// One publish-subscribe service (plus the wake word of the same name that wakes its readers).
#[derive(Debug)]
pub struct ServiceSpec {
    pub name: &'static str,
    /// iceoryx2 type name of the payload (`acts::<Type>@v<LAYOUT_VERSION>`), checked against
    /// the task's types when a port is opened.
    pub sample: fn() -> &'static str,
    /// The one process that publishes it.
    pub publisher: &'static str,
    /// Every process that reads it; the ready barrier waits for all of them.
    pub readers: &'static [&'static str],
}

impl ServiceSpec {
    pub const fn of<T: ZeroCopySend>(
        name: &'static str,
        publisher: &'static str,
        readers: &'static [&'static str],
    ) -> Self {
        Self {
            name,
            sample: crate::type_name_of::<T>,
            publisher,
            readers,
        }
    }
}

/// What starts a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// The process's own absolute-deadline timer (period from its `[processes.<name>]`).
    Timer,
    /// A new sample on this input (an index into [`ProcessSpec::inputs`]).
    OnInput(usize),
}

/// Where an output's chain origin (the operator command it descends from) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// This output starts a chain (the operator command): stamped at publish.
    Starts,
    /// Carried from this input (an index into [`ProcessSpec::inputs`]).
    From(usize),
}

/// One process of the session.
#[derive(Debug)]
pub struct ProcessSpec {
    pub name: &'static str,
    /// Its inputs, in the order its task's `Inputs` tuple lists them.
    pub inputs: &'static [&'static ServiceSpec],
    /// The first `required` inputs must be fresh for a step (else the task holds) and make
    /// its input age; the later ones are read only when the task wants them.
    pub required: usize,
    /// The one service it publishes (none for the monitor).
    pub output: Option<&'static ServiceSpec>,
    pub realtime: Pacing,
    pub lockstep: Pacing,
    /// Realtime: the input that paces the cycles while the trigger is silent (an index into
    /// `inputs`), so that the process keeps running on what it still gets.
    pub fallback: Option<usize>,
    /// Lockstep: run the first cycle without waiting (the plant publishes its initial state
    /// before any actuation exists).
    pub kick_first: bool,
    pub origin: Origin,
    /// Record the chain latency on this input: the first sample that carries our origin.
    pub chain_on: Option<usize>,
}

/// Readers of every sample besides the control processes.
pub const MONITOR: &str = "monitor";

pub static HAPTIC_COMMAND: ServiceSpec =
    ServiceSpec::of::<HapticCommand>("acts/haptic_command", "haptic", &["generator", MONITOR]);
pub static REFERENCE: ServiceSpec =
    ServiceSpec::of::<Reference>("acts/reference", "generator", &["controller", MONITOR]);
pub static ACTUATION: ServiceSpec = ServiceSpec::of::<Actuation>(
    "acts/actuation",
    "controller",
    &["plant", "generator", MONITOR],
);
pub static PLANT_STATE: ServiceSpec = ServiceSpec::of::<PlantState>(
    "acts/plant_state",
    "plant",
    &["haptic", "generator", "controller", MONITOR],
);

/// Every sample service, in chain order.
pub static SERVICES: [&ServiceSpec; 4] = [&HAPTIC_COMMAND, &REFERENCE, &ACTUATION, &PLANT_STATE];

/// The 1 kHz device loop (4.1.1, 4.4): plant state in, operator command out.
pub static HAPTIC: ProcessSpec = ProcessSpec {
    name: "haptic",
    inputs: &[&PLANT_STATE],
    required: 1,
    output: Some(&HAPTIC_COMMAND),
    realtime: Pacing::Timer,
    lockstep: Pacing::OnInput(0),
    kick_first: false,
    fallback: None,
    origin: Origin::Starts,
    chain_on: Some(0),
};

/// The shared-control generator (4.1.2, 4.2). Both modes: the operator command paces it (the
/// command of tick k completes the inputs of tick k), so a command reaches the plant within
/// the period it was issued in. Realtime: while commands stop, the plant state paces it. The
/// actuation is read only to rejoin at the reference the controller tracked.
pub static GENERATOR: ProcessSpec = ProcessSpec {
    name: "generator",
    inputs: &[&HAPTIC_COMMAND, &PLANT_STATE, &ACTUATION],
    required: 2,
    output: Some(&REFERENCE),
    realtime: Pacing::OnInput(0),
    lockstep: Pacing::OnInput(0),
    kick_first: false,
    fallback: Some(1),
    origin: Origin::From(0),
    chain_on: None,
};

/// The controller (4.3): reference and measured state in, UAV thrust and torque out. Realtime:
/// while references stop, the plant state paces it (it holds the payload closed loop).
pub static CONTROLLER: ProcessSpec = ProcessSpec {
    name: "controller",
    inputs: &[&REFERENCE, &PLANT_STATE],
    required: 2,
    output: Some(&ACTUATION),
    realtime: Pacing::OnInput(0),
    lockstep: Pacing::OnInput(0),
    kick_first: false,
    fallback: Some(1),
    origin: Origin::From(0),
    chain_on: None,
};

/// The physics plant (5): actuation in, the state of tick k out.
pub static PLANT: ProcessSpec = ProcessSpec {
    name: "plant",
    inputs: &[&ACTUATION],
    required: 1,
    output: Some(&PLANT_STATE),
    realtime: Pacing::Timer,
    lockstep: Pacing::OnInput(0),
    kick_first: true,
    fallback: None,
    origin: Origin::From(0),
    chain_on: None,
};

/// The control processes in chain order (the order of reports). The launcher starts readers
/// before publishers: the monitor first, then these in reverse ([`launch_order`]).
pub static PROCESSES: [&ProcessSpec; 4] = [&HAPTIC, &GENERATOR, &CONTROLLER, &PLANT];

/// Lockstep: the input that paces the process two places after `name` in the chain (the
/// chain is a ring: the plant's state paces the haptic loop). On two CPUs that process runs
/// on `name`'s CPU, and `name` announces its coming sample on this service's word.
pub fn after_next_trigger(name: &str) -> Option<&'static ServiceSpec> {
    let i = PROCESSES.iter().position(|p| p.name == name)?;
    let p = PROCESSES[(i + 2) % PROCESSES.len()];
    match p.lockstep {
        Pacing::OnInput(k) => p.inputs.get(k).copied(),
        Pacing::Timer => None,
    }
}

/// Names of the control processes in chain order.
pub fn process_names() -> [&'static str; 4] {
    PROCESSES.map(|p| p.name)
}

/// Names of every process in the order the launcher starts them.
pub fn launch_order() -> impl Iterator<Item = &'static str> {
    core::iter::once(MONITOR).chain(PROCESSES.iter().rev().map(|p| p.name))
}

/// Prefix of the statistics service of a process (followed by its name); read by the monitor.
pub const STATS_PREFIX: &str = "acts/stats/";

/// The statistics service of `process` (published by its runner, read by the monitor).
pub fn stats_service(process: &str) -> String {
    format!("{STATS_PREFIX}{process}")
}

/// Prefix of the heartbeat blackboard of a process (followed by `<name>/<pid>`; `Heartbeat`,
/// realtime only); read by the launcher, which restarts a stalled process.
pub const HEARTBEAT_PREFIX: &str = "acts/heartbeat/";

/// The control process named `name`.
pub fn process(name: &str) -> Option<&'static ProcessSpec> {
    PROCESSES.iter().copied().find(|p| p.name == name)
}

/// The process that joins the two sides of a session split across machines.
pub const BRIDGE: &str = "bridge";

/// Which processes of a session run on this machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Side {
    /// Every process (one machine).
    #[default]
    All,
    /// The operator's station: the haptic process and the bridge.
    Station,
    /// The vehicle side: generator, controller, plant, monitor and the bridge.
    Vehicle,
}

impl Side {
    pub fn as_str(self) -> &'static str {
        match self {
            Side::All => "all",
            Side::Station => "station",
            Side::Vehicle => "vehicle",
        }
    }

    /// The other side of a split session (`All` has none: itself).
    pub fn peer(self) -> Side {
        match self {
            Side::All => Side::All,
            Side::Station => Side::Vehicle,
            Side::Vehicle => Side::Station,
        }
    }

    /// Whether `process` (a control process, the monitor or the bridge) runs on this side.
    pub fn runs(self, process: &str) -> bool {
        match self {
            Side::All => process != BRIDGE,
            Side::Station => matches!(process, "haptic" | BRIDGE),
            Side::Vehicle => process != "haptic",
        }
    }

    /// How many subscribers a publisher of `readers` has on this side: the readers that run
    /// here, and the bridge for those that run on the other side.
    pub fn readers(self, readers: &[&str]) -> usize {
        let here = self.local_readers(readers);
        here + usize::from(here < readers.len())
    }

    /// How many of `readers` run on this side (what the bridge, publishing for the other
    /// side, waits for).
    pub fn local_readers(self, readers: &[&str]) -> usize {
        readers.iter().filter(|r| self.runs(r)).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_process_announces_the_trigger_of_the_one_that_shares_its_cpu() {
        let names = process_names();
        let want = [
            ("haptic", "acts/reference"),
            ("generator", "acts/actuation"),
            ("controller", "acts/plant_state"),
            ("plant", "acts/haptic_command"),
        ];
        for (name, service) in want {
            let s = after_next_trigger(name).expect(name);
            assert_eq!(s.name, service, "{name}");
            // Two places on in a ring of four: the same CPU of the two (chain index mod 2),
            // and that process's lockstep trigger.
            let me = names.iter().position(|n| *n == name).unwrap();
            let it = PROCESSES[(me + 2) % 4];
            assert_eq!(me % 2, ((me + 2) % 4) % 2);
            assert!(matches!(it.lockstep, Pacing::OnInput(k) if it.inputs[k].name == service));
        }
        assert!(after_next_trigger(MONITOR).is_none());
    }

    #[test]
    fn every_reader_reads_what_the_table_says() {
        for s in SERVICES {
            let publishers: Vec<_> = PROCESSES
                .iter()
                .filter(|p| p.output.is_some_and(|o| core::ptr::eq(o, s)))
                .map(|p| p.name)
                .collect();
            assert_eq!(publishers, [s.publisher], "{}", s.name);
            let mut readers: Vec<_> = PROCESSES
                .iter()
                .filter(|p| p.inputs.iter().any(|i| core::ptr::eq(*i, s)))
                .map(|p| p.name)
                .collect();
            readers.push(MONITOR);
            let mut listed = s.readers.to_vec();
            listed.sort_unstable();
            readers.sort_unstable();
            assert_eq!(readers, listed, "{}", s.name);
        }
    }

    /// Split across two machines, every reader of a service is either on the publisher's side
    /// or behind the bridge, which counts once.
    #[test]
    fn a_split_session_counts_the_bridge_for_the_readers_beyond_it() {
        assert_eq!(Side::All.readers(PLANT_STATE.readers), 4);
        assert_eq!(Side::Vehicle.readers(PLANT_STATE.readers), 4);
        assert_eq!(Side::Station.readers(HAPTIC_COMMAND.readers), 1);
        assert_eq!(Side::Vehicle.readers(REFERENCE.readers), 2);
        // What the bridge itself waits for when it publishes the other side's samples.
        assert_eq!(Side::Vehicle.local_readers(HAPTIC_COMMAND.readers), 2);
        assert_eq!(Side::Station.local_readers(PLANT_STATE.readers), 1);
        // The monitor, which reads every process's statistics, runs on the vehicle.
        assert_eq!(Side::Station.readers(&[MONITOR]), 1);
        assert_eq!(Side::Vehicle.readers(&[MONITOR]), 1);
        for p in launch_order() {
            assert!(Side::All.runs(p));
            assert_ne!(Side::Station.runs(p), Side::Vehicle.runs(p), "{p}");
        }
        assert!(!Side::All.runs(BRIDGE));
        assert!(Side::Station.runs(BRIDGE) && Side::Vehicle.runs(BRIDGE));
    }

    #[test]
    fn pacing_and_origin_indices_name_inputs() {
        for p in PROCESSES {
            for pacing in [p.realtime, p.lockstep] {
                if let Pacing::OnInput(i) = pacing {
                    assert!(i < p.inputs.len(), "{}", p.name);
                }
            }
            if let Origin::From(i) = p.origin {
                assert!(i < p.inputs.len(), "{}", p.name);
            }
            assert!(p.chain_on.is_none_or(|i| i < p.inputs.len()));
            assert!(p.fallback.is_none_or(|i| i < p.inputs.len()));
            // What paces a process is something it needs.
            assert!(
                p.required >= 1 && p.required <= p.inputs.len(),
                "{}",
                p.name
            );
            for pacing in [p.realtime, p.lockstep] {
                if let Pacing::OnInput(i) = pacing {
                    assert!(i < p.required, "{}", p.name);
                }
            }
            assert!(p.fallback.is_none_or(|i| i < p.required), "{}", p.name);
        }
    }
}
