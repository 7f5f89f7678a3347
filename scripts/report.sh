#!/usr/bin/env bash
# Regenerate a session's report and figures from its recording alone:
#   scripts/report.sh RECORDING [--out DIR]
# Writes DIR/report.json, DIR/report.txt and DIR/figures/*.png; DIR defaults to the
# recording's directory. Builds acts-report (release) when needed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ! cargo build --release --quiet -p acts-report --manifest-path "$root/Cargo.toml"; then
  echo "report.sh: build failed" >&2
  exit 1
fi
exec "${CARGO_TARGET_DIR:-$root/target}/release/acts-report" "$@"
