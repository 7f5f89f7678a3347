#!/usr/bin/env bash
# Run one acts session: builds the release binaries when needed, then hands over to acts-launch.
#   scripts/launch.sh [--config FILE] [--mode realtime|lockstep] [--duration S] [--out DIR]
# Every process's log goes to DIR/logs/; the report to DIR/report.json and DIR/report.txt.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# cargo decides what is stale; a fresh build prints progress, an up-to-date one is quiet.
if ! cargo build --release --quiet --workspace --bins; then
  echo "launch.sh: build failed" >&2
  exit 1
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)}"
# The binaries are where cargo put them (CARGO_TARGET_DIR, if set, is relative to the repo).
exec "${CARGO_TARGET_DIR:-$root/target}/release/acts-launch" "$@"
