#!/usr/bin/env bash
# Kill/restart soak: one realtime session in which the victim is killed (SIGKILL) N times, each
# time after the restarted process runs again, then a check that nothing of the session is left
# under /dev/shm, /tmp/iceoryx2 or /tmp:
#   scripts/restart-soak.sh [--cycles N] [--victim haptic|generator|controller]
#                           [--signal KILL|STOP] [--config FILE] [--out DIR]
# --signal STOP stops the victim instead (never resumed): the launcher's stall watch kills it
# (from 1 s after a process's first heartbeat, so a cycle takes over a second).
# The session lasts 10 s + 0.5 s (STOP: 1.5 s) per cycle (realtime hover by default), with
# processes.<victim>.max_restarts = N + 10. During the session the script also counts the
# session's entries after every restart: they must not grow with the restarts (more than 10
# over the first count fails; the launcher's final sweep would hide a leak otherwise).
# Exits 1 if anything is left, the entries grew, a restart did not come back within 10 s, or
# the session failed (not completed, launcher exit not 0, fewer than N restarts in its
# report). Defaults: 100 SIGKILLs of the generator; DIR defaults to runs/restart-soak-<time>.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin="${CARGO_TARGET_DIR:-target}/release"
usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; }
cycles=100 victim=generator signal=KILL config=config/hover.toml out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --cycles) cycles="${2:?--cycles needs a number}"; shift 2 ;;
    --victim) victim="${2:?--victim needs a process}"; shift 2 ;;
    --signal) signal="${2:?--signal needs KILL or STOP}"; shift 2
      [[ $signal == KILL || $signal == STOP ]] || { echo "restart-soak.sh: --signal $signal: KILL or STOP" >&2; exit 2; } ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "restart-soak.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $cycles =~ ^[0-9]+$ && $cycles -ge 1 && $cycles -le 990 ]] \
  || { echo "restart-soak.sh: --cycles $cycles: a whole number in 1..990" >&2; exit 2; }
case "$victim" in haptic|generator|controller) ;;
  *) echo "restart-soak.sh: --victim $victim: haptic, generator or controller (the plant cannot restart)" >&2; exit 2 ;;
esac
[[ -f $config ]] || { echo "restart-soak.sh: no config file $config" >&2; exit 2; }
out="${out:-runs/restart-soak-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out"
if ! cargo build --release --quiet --workspace --bins; then
  echo "restart-soak.sh: build failed" >&2
  exit 1
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"

# The config with room for every restart: max_restarts under [processes.<victim>].
max=$((cycles + 10))
cfg="$out/soak.toml"
if grep -q "^\[processes\.$victim\]" "$config"; then
  sed "/^\[processes\.$victim\]/a max_restarts = $max" "$config" > "$cfg"
else
  { cat "$config"; printf '\n[processes.%s]\nmax_restarts = %s\n' "$victim" "$max"; } > "$cfg"
fi
if [[ $signal == KILL ]]; then seconds=$((10 + (cycles + 1) / 2)); else seconds=$((10 + (3 * cycles + 1) / 2)); fi
session="soak_$$"
prefix="acts_${session}_"
# Everything of the session where iceoryx2 0.10 keeps things (and /tmp, for anything else).
entries() {
  { find /dev/shm /tmp/iceoryx2 -name "${prefix}*" 2>/dev/null || true
    find /tmp -maxdepth 1 -name "${prefix}*" 2>/dev/null || true; } | sort -u
}
pid_of() { pgrep -f "acts-$1 .*--session $session( |\$)" | head -n 1; }
back() { grep -c "process \`$victim\` runs again" "$out/launch.txt" 2>/dev/null || true; }

echo "soak: $cycles SIG$signal of $victim in a ${seconds} s realtime session ($session) -> $out"
started=$(date +%s%N)
"$bin"/acts-launch --config "$cfg" --mode realtime --duration "$seconds" --session "$session" \
  --out "$out" --quiet > "$out/launch.txt" 2>&1 </dev/null &
launcher=$!
pid=""
for _ in $(seq 1 600); do
  pid=$(pid_of "$victim" || true)
  [[ -n $pid ]] && break
  sleep 0.1
done
status=0
[[ -n $pid ]] || { echo "soak: $victim did not start; see $out/logs/"; status=1; }
sleep 2  # past the ready barrier
first="" last="" done_cycles=0
while [[ $status -eq 0 && $done_cycles -lt $cycles ]]; do
  pid=$(pid_of "$victim" || true)
  if [[ -z $pid ]]; then echo "soak: no $victim to kill at cycle $((done_cycles + 1))"; status=1; break; fi
  kill -"$signal" "$pid" 2>/dev/null || true
  done_cycles=$((done_cycles + 1))
  t0=$(date +%s%N)
  until [[ $(back) -ge $done_cycles ]]; do
    if (( $(date +%s%N) - t0 > 10000000000 )); then
      echo "soak: restart $done_cycles of $victim did not run again within 10 s"; status=1; break
    fi
    if ! kill -0 "$launcher" 2>/dev/null; then
      echo "soak: the session ended at cycle $done_cycles"; status=1; break
    fi
    sleep 0.01
  done
  entries > "$out/entries-last.txt"
  n=$(wc -l < "$out/entries-last.txt")
  [[ -z $first ]] && { first=$n; cp "$out/entries-last.txt" "$out/entries-first.txt"; }
  last=$n
  sleep 0.2
done
ended_at=$(date +%s%N)
exit_code=0
wait "$launcher" || exit_code=$?
left=$(entries)

echo "soak: $done_cycles SIG$signal done $(( (ended_at - started) / 1000000 )) ms after the launch; session entries after the first restart: ${first:-?}, after the last: ${last:-?}"
report="$out/report.json"
ended=$(grep -m 1 -o '^  "ended": *"[a-z]*"' "$report" 2>/dev/null | sed 's/.*"\([a-z]*\)"$/\1/' || true)
count=$(tr -d ' \n' < "$report" 2>/dev/null | grep -o "\"restart_counts\":{[^}]*}" | grep -o "\"$victim\":[0-9]*" | cut -d: -f2 || true)
lines=$(wc -l < "$out/restarts.jsonl" 2>/dev/null || echo 0)
stalls=$(grep -c '"cause":"stalled"' "$out/restarts.jsonl" 2>/dev/null || true)
echo "soak: launcher exit $exit_code, session ${ended:-without a report}, report: ${count:-?} restarts of $victim ($lines logged, ${stalls:-0} of them stalls)"
if [[ -n $left ]]; then
  echo "soak: left behind:"; echo "$left" | sed 's/^/  /'; status=1
else
  echo "soak: nothing of $session left under /dev/shm, /tmp/iceoryx2 or /tmp"
fi
[[ -n $first && -n $last && $last -gt $((first + 10)) ]] && { echo "soak: the session's entries grew from $first to $last (lists: $out/entries-{first,last}.txt)"; status=1; }
[[ $exit_code -eq 0 && $ended == completed ]] || { echo "soak: the session failed; see $out/launch.txt"; status=1; }
[[ -n $count && $count -ge $cycles ]] || { echo "soak: the report counts ${count:-no} restarts, expected $cycles"; status=1; }
[[ $status -eq 0 ]] && echo "soak: pass" || echo "soak: FAIL"
exit $status
