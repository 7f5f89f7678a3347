#!/usr/bin/env bash
# Check a config's formation, or make a well-conditioned one:
#   scripts/formation.sh check CONFIG
#   scripts/formation.sh make --cables M [--length L] [--elevation DEG] [--config CONFIG]
# `check` prints the wrench matrix's condition number, the closest UAVs and cables, the largest
# force and torque the tension distribution holds along each axis and the feasible elevation
# range; `make` prints a [system.formation] block for 6..16 cables. Builds the release
# binaries when needed (the same build as launch.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ! cargo build --release --quiet --workspace --bins --manifest-path "$root/Cargo.toml"; then
  echo "formation.sh: build failed" >&2
  exit 1
fi
exec "${CARGO_TARGET_DIR:-$root/target}/release/acts-formation" "$@"
