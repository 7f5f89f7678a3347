#!/usr/bin/env bash
# Check this machine's real-time set-up before a hardware-in-the-loop session:
#   scripts/rt-check.sh [--seconds N] [--config FILE] [--compare]
# Prints the kernel's preemption model, whether SCHED_FIFO, mlockall, CPU affinity and
# /dev/cpu_dma_latency are permitted, RT throttling, and the lateness percentiles of a bare
# 1 kHz timer for N s (default 10) with the [realtime] options a session applies (acts's
# defaults, or FILE's); --compare also measures it with every option off. Then, per CPU, the
# periodic interrupt (the scheduler tick) a thread spinning 2 s on it meets: how often, how
# long, at which phase of the millisecond, and how fast that phase drifts. Run it on an idle
# machine: it is the floor the report's timed loops are judged against.
# Builds the release binaries when needed (the same build as launch.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ! cargo build --release --quiet --workspace --bins --manifest-path "$root/Cargo.toml"; then
  echo "rt-check.sh: build failed" >&2
  exit 1
fi
exec "${CARGO_TARGET_DIR:-$root/target}/release/acts-rt-check" "$@"
