#!/usr/bin/env bash
# A fault campaign: stall each control process (kill -STOP, then -CONT) for 0.05 / 0.5 / 2 s,
# kill it (SIGKILL: realtime restarts it, it rejoins), and make each process, the plant too,
# publish NaN and then garbage samples for 0.2 s (config [[inject]]), one session per fault;
# then judge every session by the campaign's marks:
#   scripts/faults.sh [--mode realtime|lockstep] [--config FILE] [--out DIR] [--seconds S]
#                     [--seed N] [--only "NAME ..."]
# --only runs just the named faults (e.g. "controller-stop-2 haptic-kill plant-nan"); the
# others keep their seeded times.
# Marks: the session completes, tensions within [0.1, 10] N, no collision, the payload within
# 5 cm of where it was while degraded, (realtime) a reader notices a silence within 20 ms, and
# the scenario's own marks pass. Each fault strikes at a time drawn (seeded) from [2, S - 3] s.
# Prints one table (acts-faults) and exits non-zero if any fault misses a mark. Each session
# goes to DIR/<victim>-stop-<s>/, DIR/<victim>-kill/ or DIR/<victim>-<nan|garbage>/. DIR
# defaults to runs/faults-<time>. Default: realtime hover, 8 s sessions, seed 1 (~3 min for
# the twenty faults). In lockstep a stall pauses virtual time (by design) and a kill or an
# injection is deterministic.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# The binaries cargo builds (CARGO_TARGET_DIR when set).
bin="${CARGO_TARGET_DIR:-$root/target}/release"
usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; }
mode=realtime config=config/hover.toml out="" seconds=8 seed=1 only=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --mode) mode="${2:?--mode needs realtime or lockstep}"; shift 2
      [[ $mode == lockstep || $mode == realtime ]] || { echo "faults.sh: --mode $mode: realtime or lockstep" >&2; exit 2; } ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --seconds) seconds="${2:?--seconds needs a number}"; shift 2 ;;
    --seed) seed="${2:?--seed needs a number}"; shift 2 ;;
    --only) only="${2:?--only needs fault names}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "faults.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ -f $config ]] || { echo "faults.sh: no config file $config" >&2; exit 2; }
[[ $seconds =~ ^[0-9]+$ && $seconds -ge 6 ]] || { echo "faults.sh: --seconds $seconds: a whole number, at least 6" >&2; exit 2; }
RANDOM=$seed
out="${out:-runs/faults-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out"
if ! cargo build --release --quiet --workspace --bins; then
  echo "faults.sh: build failed" >&2
  exit 1
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"

# Pid of acts-<name> in session <session>.
pid_of() { pgrep -f "acts-$1 .*--session $2( |\$)" | head -n 1; }

dirs=()
for victim in haptic generator controller plant; do
  faults="0.05 0.5 2 kill nan garbage"
  # The plant is the world: it is not stalled or killed (that ends a session by design).
  [[ $victim == plant ]] && faults="nan garbage"
  for fault in $faults; do
    case $fault in
      kill) name="$victim-kill" case="$victim kill" ;;
      nan|garbage) name="$victim-$fault" case="$victim $fault" ;;
      *) name="$victim-stop-$fault" case="$victim stop $fault" ;;
    esac
    dir="$out/$name"
    session="faults_${name//[.-]/_}_$$"
    # When it strikes: seconds after the victim started, in [2, S - 3) with 0.1 s steps.
    at=$(( 20 + RANDOM % ((seconds - 5) * 10) ))
    at="$((at / 10)).$((at % 10))"
    if [[ -n $only && " $only " != *" $name "* ]]; then continue; fi
    mkdir -p "$dir"
    echo "$case" > "$dir/case.txt"
    echo "$at" > "$dir/at.txt"
    echo "[$case at $at s] $dir"
    run_config="$config"
    if [[ $fault == nan || $fault == garbage ]]; then
      # The victim corrupts its own output from `at` for 0.2 s.
      run_config="$dir/config.toml"
      { cat "$config"; printf '\n[[inject]]\nprocess = "%s"\nkind = "%s"\nat_s = %s\nfor_s = 0.2\n' \
          "$victim" "$fault" "$at"; } > "$run_config"
    fi
    "$bin"/acts-launch --config "$run_config" --mode "$mode" --duration "$seconds" \
      --session "$session" --out "$dir" --quiet > "$dir/launch.txt" 2>&1 </dev/null &
    launcher=$!
    # Wait for the victim, then 3 s of the session.
    pid=""
    for _ in $(seq 1 600); do
      pid=$(pid_of "$victim" "$session" || true)
      [[ -n $pid ]] && break
      sleep 0.1
    done
    if [[ $fault == nan || $fault == garbage ]]; then
      : # the session injects by itself
    elif [[ -n $pid ]]; then
      sleep "$at"
      if [[ $fault == kill ]]; then
        kill -KILL "$pid" 2>/dev/null || true
      else
        kill -STOP "$pid" 2>/dev/null || true
        sleep "$fault"
        kill -CONT "$pid" 2>/dev/null || true
      fi
    else
      echo "      $victim did not start; see $dir/logs/"
    fi
    status=0
    wait "$launcher" || status=$?
    echo "$status" > "$dir/exit"
    dirs+=("$dir")
  done
done
echo
status=0
"$bin"/acts-faults "${dirs[@]}" | tee "$out/faults.txt" || status=$?
echo "table: $out/faults.txt"
exit $status
