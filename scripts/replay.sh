#!/usr/bin/env bash
# Re-run a recorded session from its recording alone (its config and operator commands):
#   scripts/replay.sh RECORDING [--out DIR] [--mode lockstep|realtime]
# In lockstep the re-run reproduces the session: same outcome, same states to the last bit.
set -euo pipefail
if [[ $# -lt 1 || "$1" == -* ]]; then
  echo "usage: scripts/replay.sh RECORDING [--out DIR] [--mode lockstep|realtime]" >&2
  exit 2
fi
rec="$1"; shift
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exec "$root/scripts/launch.sh" --replay "$rec" "$@"
