//! acts-plant: one task over the kit's runner (see `acts_plant::task`).

fn main() -> std::process::ExitCode {
    acts_kit::run_task::<acts_plant::task::PlantTask>()
}
