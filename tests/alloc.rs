//! No allocation in the cycles: every process's task (the code a runner calls each cycle) is
//! driven by hand in one thread, in the lockstep order of the chain (plant -> haptic ->
//! generator -> controller -> plant), with a counting global allocator. After a start-up of
//! 1,000 ticks, 10,000 ticks of the translation scenario (the virtual operator flying it, the
//! avoidance and the DIB at work) must allocate nothing in the haptic, generator and controller
//! tasks. The plant's steps are rapier's: their allocations are counted and reported, and must
//! stay the same few per step. Kept in its own test binary (one global allocator per binary).

use acts_config::Config;
use acts_controller::task::ControllerTask;
use acts_generator::task::GeneratorTask;
use acts_haptic::task::HapticTask;
use acts_kit::alloc_count::{CountingAllocator, allocations_during};
use acts_kit::task::{Context, HoldCause, Latest, Out, Task};
use acts_kit::{Cycle, Mode};
use acts_plant::task::PlantTask;
use acts_shm_types::{Actuation, HapticCommand, PlantState, Reference};
use std::cell::RefCell;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// One task with its output, as a runner holds them.
struct Driven<T: Task> {
    task: T,
    out: Out<T::Output>,
    /// Allocations in its steps after start-up.
    allocations: usize,
}

impl<T: Task> Driven<T>
where
    T::Output: Default,
{
    fn new(ctx: &Context) -> Self {
        let mut task = T::new(ctx).unwrap_or_else(|e| panic!("{}: {e}", T::SPEC.name));
        let mut out = Out::default();
        task.start(&mut out)
            .unwrap_or_else(|e| panic!("{}: {e}", T::SPEC.name));
        Self {
            task,
            out,
            allocations: 0,
        }
    }
}

const START_UP: u64 = 1_000;
const CYCLES: u64 = 10_000;

#[test]
fn the_tasks_do_not_allocate_in_their_cycles() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cfg = Config::load(&root.join("config/translation.toml")).expect("translation config");
    let ctx = Context {
        config: &cfg,
        mode: Mode::Lockstep,
        ticks: START_UP + CYCLES + 10,
        rejoin: false,
        side: acts_shm_types::topology::Side::All,
    };
    let mut plant = Driven::<PlantTask>::new(&ctx);
    let mut haptic = Driven::<HapticTask>::new(&ctx);
    let mut generator = Driven::<GeneratorTask>::new(&ctx);
    let mut controller = Driven::<ControllerTask>::new(&ctx);
    let state = RefCell::new(PlantState::default());
    let command = RefCell::new(HapticCommand::default());
    let reference = RefCell::new(Reference::default());
    let actuation = RefCell::new(Actuation::default());
    let mut plant_steps = Vec::with_capacity(CYCLES as usize);
    // The plant's first cycle publishes the initial state without inputs.
    plant
        .task
        .hold(
            &Cycle::at_tick(0),
            &(Latest::missing(),),
            &mut plant.out,
            HoldCause::Inputs,
        )
        .expect("initial state");
    *state.borrow_mut() = plant.out.sample;
    for tick in 0..START_UP + CYCLES {
        let counting = tick >= START_UP;
        let c = Cycle::at_tick(tick);
        let (r, n) = allocations_during(|| {
            let inputs = (Latest::fresh_at(state.borrow(), tick),);
            haptic.out.tick = tick;
            haptic.task.step(&c, &inputs, &mut haptic.out)
        });
        r.unwrap_or_else(|e| panic!("haptic at tick {tick}: {e:?}"));
        *command.borrow_mut() = haptic.out.sample;
        let (r, m) = allocations_during(|| {
            let inputs = (
                Latest::fresh_at(command.borrow(), tick),
                Latest::fresh_at(state.borrow(), tick),
                Latest::fresh_at(actuation.borrow(), tick.saturating_sub(1)),
            );
            generator.out.tick = tick;
            generator.task.step(&c, &inputs, &mut generator.out)
        });
        r.unwrap_or_else(|e| panic!("generator at tick {tick}: {e:?}"));
        *reference.borrow_mut() = generator.out.sample;
        let (r, k) = allocations_during(|| {
            let inputs = (
                Latest::fresh_at(reference.borrow(), tick),
                Latest::fresh_at(state.borrow(), tick),
            );
            controller.out.tick = tick;
            controller.task.step(&c, &inputs, &mut controller.out)
        });
        r.unwrap_or_else(|e| panic!("controller at tick {tick}: {e:?}"));
        *actuation.borrow_mut() = controller.out.sample;
        let (r, p) = allocations_during(|| {
            let inputs = (Latest::fresh_at(actuation.borrow(), tick),);
            plant
                .task
                .step(&Cycle::at_tick(tick + 1), &inputs, &mut plant.out)
        });
        r.unwrap_or_else(|e| panic!("plant at tick {tick}: {e:?}"));
        *state.borrow_mut() = plant.out.sample;
        if counting {
            haptic.allocations += n;
            generator.allocations += m;
            controller.allocations += k;
            plant.allocations += p;
            plant_steps.push(p);
        }
    }
    // The scenario ran: the payload moved toward the passage.
    let x = state.borrow().truth.payload_position[0];
    assert!(x < 15.0 - 1.0, "the payload did not move (x = {x} m)");
    plant_steps.sort_unstable();
    let median = plant_steps[plant_steps.len() / 2];
    let max = *plant_steps.last().unwrap();
    eprintln!(
        "allocations in {CYCLES} cycles: haptic {}, generator {}, controller {}, plant (rapier) {} \
         (per step median {median}, max {max})",
        haptic.allocations, generator.allocations, controller.allocations, plant.allocations
    );
    assert_eq!(haptic.allocations, 0, "haptic task allocates");
    assert_eq!(generator.allocations, 0, "generator task allocates");
    assert_eq!(controller.allocations, 0, "controller task allocates");
    // rapier's: the same few per step (it keeps most buffers), never growing with time.
    assert_eq!(
        median, max,
        "plant steps allocate more as the session goes on"
    );
    assert!(max <= 16, "a plant step allocated {max} times");
}
