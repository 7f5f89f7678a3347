#!/usr/bin/env bash
# Soak: one long realtime session, then its latency table beside the machine floor, deadline
# misses, each process's memory at the start and at the end, and the chain latency:
#   scripts/soak.sh [--minutes N] [--config FILE] [--no-record] [--out DIR]
# Default 17 minutes of the realtime hover (config/hover.toml): 1,020,000 haptic cycles, past
# the 10^6 the real-time acceptance asks for. Memory is each process's resident set (VmRSS)
# 30 s after the start and 30 s before the end; growth beyond 1 MiB (allocator noise) fails.
# The monitor's recording keeps each chunk's index for the file's summary (~1 KiB per MiB
# written, 2.8 MB per simulated second): its allowance grows by that. The recording needs
# ~170 MB of disk per minute; --no-record turns it off ([monitor] record = false).
# Exits 1 if the session fails, a process grows, or fewer than N*60000 haptic cycles ran.
# DIR defaults to runs/soak-<time>; it holds the session (report, recording), soak.txt and
# memory.tsv.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin="${CARGO_TARGET_DIR:-target}/release"
usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }
minutes=17 config=config/hover.toml out="" record=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --minutes) minutes="${2:?--minutes needs a number}"; shift 2 ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --no-record) record=0; shift ;;
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "soak.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $minutes =~ ^[0-9]+$ && $minutes -ge 2 && $minutes -le 60 ]] \
  || { echo "soak.sh: --minutes $minutes: a whole number in 2..60" >&2; exit 2; }
[[ -f $config ]] || { echo "soak.sh: no config file $config" >&2; exit 2; }
out="${out:-runs/soak-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out"
if [[ $record == 1 ]]; then
  need_mb=$((minutes * 60 * 3))
  free_mb=$(df -Pm "$out" | awk 'NR == 2 {print $4}')
  if (( free_mb < need_mb + 500 )); then
    echo "soak.sh: the recording needs ~$need_mb MB under $out, $free_mb MB are free: free some, or --no-record" >&2
    exit 2
  fi
else
  grep -q '^\[monitor\]' "$config" && { echo "soak.sh: --no-record: $config has its own [monitor] section; set record = false there" >&2; exit 2; }
  { cat "$config"; printf '\n[monitor]\nrecord = false\n'; } > "$out/soak.toml"
  config="$out/soak.toml"
fi
if ! cargo build --release --quiet --workspace --bins; then
  echo "soak.sh: build failed" >&2
  exit 1
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"
seconds=$((minutes * 60))
session="soak_$$"
procs=(haptic generator controller plant monitor)
rss_kib() { awk '/^VmRSS:/ {v = $2} END {print v + 0}' "/proc/$1/status" 2>/dev/null || echo 0; }
pid_of() { pgrep -f "acts-$1 .*--session $session( |\$)" | head -n 1; }

"$bin"/acts-launch --config "$config" --mode realtime --duration "$seconds" \
  --session "$session" --out "$out/session" --quiet > "$out/launch.txt" 2>&1 </dev/null &
launcher=$!
trap 'kill -INT $launcher 2>/dev/null; wait $launcher 2>/dev/null; exit 130' INT TERM
echo "soak: $minutes min realtime session ($config) -> $out/session"
declare -A start end
sample() { # $1: start|end
  for p in "${procs[@]}"; do
    pid=$(pid_of "$p" || true)
    v=0; [[ -n $pid ]] && v=$(rss_kib "$pid")
    if [[ $1 == start ]]; then start[$p]=$v; else end[$p]=$v; fi
  done
}
t0=$SECONDS
sleep 30; sample start
while (( SECONDS - t0 < seconds - 30 )) && kill -0 $launcher 2>/dev/null; do
  sleep 10
  printf '\rsoak: %d of %d s' $((SECONDS - t0)) "$seconds"
done
echo
sample end
rc=0; wait $launcher || rc=$?
trap - INT TERM
report="$out/session/report.json"
if [[ $rc -ne 0 || ! -f $report ]]; then
  echo "soak.sh: the session failed (launcher exit $rc); see $out/launch.txt" >&2
  exit 1
fi
fail=0
{
  printf 'process\tstart_kib\tend_kib\tgrowth_kib\n'
  for p in "${procs[@]}"; do
    printf '%s\t%s\t%s\t%s\n' "$p" "${start[$p]}" "${end[$p]}" $(( ${end[$p]} - ${start[$p]} ))
  done
} > "$out/memory.tsv"
for p in "${procs[@]}"; do
  allow=1024
  if [[ $p == monitor && $record == 1 ]]; then
    # The recording's chunk index: ~1 KiB per MiB written.
    mcap_mib=$(( $(stat -c %s "$out/session/session.mcap" 2>/dev/null || echo 0) / 1048576 ))
    allow=$(( allow + mcap_mib * 3 / 2 ))
  fi
  if (( ${end[$p]} - ${start[$p]} > allow )); then
    echo "soak.sh: $p grew from ${start[$p]} to ${end[$p]} KiB" >&2; fail=1
  fi
  if (( ${start[$p]} == 0 || ${end[$p]} == 0 )); then
    echo "soak.sh: no memory reading for $p" >&2; fail=1
  fi
done
cycles=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['processes']['haptic']['cycles'])" "$report" || echo 0)
if (( cycles < minutes * 60000 )); then
  echo "soak.sh: $cycles haptic cycles, fewer than $((minutes * 60000))" >&2; fail=1
fi
{
  echo "soak: $minutes min realtime, $config, commit $ACTS_GIT_REV, $cycles haptic cycles"
  sed -n '/^timing (us)/,/^chain latency/p' "$out/session/report.txt"
  echo
  echo "memory (resident, KiB): 30 s in -> 30 s before the end"
  if command -v column > /dev/null; then column -t "$out/memory.tsv"; else cat "$out/memory.tsv"; fi
} | tee "$out/soak.txt"
exit $fail
