#!/usr/bin/env bash
# Regenerate a session's report and figures from its recording alone:
#   scripts/report.sh RECORDING [--out DIR]
# Writes DIR/report.json, DIR/report.txt and DIR/figures/*.png; DIR defaults to the
# recording's directory. Builds the release binaries when needed (the same
# build as launch.sh, so a no-op after it).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ! cargo build --release --quiet --workspace --bins --manifest-path "$root/Cargo.toml"; then
  echo "report.sh: build failed" >&2
  exit 1
fi
exec "${CARGO_TARGET_DIR:-$root/target}/release/acts-report" "$@"
