//! acts-monitor: the session's observer (see `acts_monitor::run`).

fn main() -> std::process::ExitCode {
    acts_kit::main_with("monitor", acts_monitor::run::run)
}
