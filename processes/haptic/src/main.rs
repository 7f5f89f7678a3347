//! acts-haptic: one task over the kit's runner (see `acts_haptic::task`).

fn main() -> std::process::ExitCode {
    acts_kit::run_task::<acts_haptic::task::HapticTask>()
}
