//! acts-controller: one task over the kit's runner (see `acts_controller::task`).

fn main() -> std::process::ExitCode {
    acts_kit::run_task::<acts_controller::task::ControllerTask>()
}
