#!/usr/bin/env bash
# What recording costs the real-time processes: realtime sessions of a config with the
# monitor's recording on and off, alternated, then the median over the runs of each process's
# compute and wake-lateness p99 side by side.
#   scripts/bench-recording.sh [--config FILE] [--duration S] [--runs N] [--out DIR] [--no-build]
# Defaults: config/hover.toml, 20 s, 3 runs of each, DIR = runs/bench-recording. Needs jq.
# Builds once up front (--no-build: use the binaries in target/release as they are), then runs
# acts-launch directly so that no build runs between the measured sessions.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
config="$root/config/hover.toml"
duration=20
runs=3
out="$root/runs/bench-recording"
build=1
while [ $# -gt 0 ]; do
  case "$1" in
    --config) config="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "bench-recording.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
command -v jq >/dev/null || { echo "bench-recording.sh: needs jq" >&2; exit 1; }
if grep -q '^\[monitor\]' "$config"; then
  echo "bench-recording.sh: $config has a [monitor] table; give a config without one" >&2
  exit 1
fi
if [ "$build" = 1 ]; then
  cargo build --release --quiet --workspace --bins --manifest-path "$root/Cargo.toml"
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)}"
mkdir -p "$out"
for rec in true false; do
  { cat "$config"; printf '\n[monitor]\nrecord = %s\n' "$rec"; } > "$out/record-$rec.toml"
done
for i in $(seq 1 "$runs"); do
  for rec in true false; do
    echo "run $i, record = $rec" >&2
    "${CARGO_TARGET_DIR:-$root/target}/release/acts-launch" --config "$out/record-$rec.toml" --mode realtime \
      --duration "$duration" --out "$out/record-$rec-$i" --quiet >/dev/null
  done
done
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
field() { # rec process jq-path
  for i in $(seq 1 "$runs"); do jq -r "$3" "$out/record-$1-$i/report.json"; done | median
}
{
  echo "realtime, $(basename "$config"), $duration s x $runs runs each; medians of the per-run p99 (us)"
  printf '%-12s %18s %18s %22s %22s\n' process "compute (record)" "compute (off)" "wake lateness (record)" "wake lateness (off)"
  for p in haptic generator controller plant; do
    printf '%-12s %18s %18s %22s %22s\n' "$p" \
      "$(field true "$p" ".processes.$p.compute_us.p99")" \
      "$(field false "$p" ".processes.$p.compute_us.p99")" \
      "$(field true "$p" ".processes.$p.wake_lateness_us.p99")" \
      "$(field false "$p" ".processes.$p.wake_lateness_us.p99")"
  done
  printf '%-12s %18s %18s %22s %22s\n' "floor" "" "" \
    "$(field true - ".machine_floor_us.p99")" "$(field false - ".machine_floor_us.p99")"
  printf 'recording size: %s\n' "$(du -h "$out/record-true-1/session.mcap" | cut -f1)"
} | tee "$out/summary.txt"
