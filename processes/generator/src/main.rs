//! acts-generator: one task over the kit's runner (see `acts_generator::task`).

fn main() -> std::process::ExitCode {
    acts_kit::run_task::<acts_generator::task::GeneratorTask>()
}
