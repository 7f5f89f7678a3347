#!/usr/bin/env bash
# Lockstep pace against compute at several cable counts:
#   scripts/bench-lockstep.sh [--seconds S] [--cables "6 8 12 16"] [--lockstep-cpus N] [--no-record]
#                             [--out DIR]
# For each M: the hover (config/hover.toml) with a formation from `acts-formation make
# --cables M` (2 m cables; 2.3 m for 14 and 16, where 2 m has no layout), S s (default 20) in
# lockstep, then one row: wall time per plant tick, the four processes' compute p50 summed as CPU
# time and as wall time, the tick against the CPU sum (report.json `lockstep_pace`), the whole
# cycles' CPU time summed (step plus waiting and waking), simulated s per wall s and how the
# chain handed off (sleep: one CPU, futex wake-ups; spin: two CPUs, see [realtime] lockstep_cpus).
# --lockstep-cpus: 1 or 2, as the launcher's (default: the launcher's choice). --no-record: the
# monitor records nothing. DIR defaults to runs/bench-lockstep-<time>. Run it on an idle machine.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin="${CARGO_TARGET_DIR:-target}/release"
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
seconds=20 cables="6 8 12 16" out="" cpus=() record=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds="${2:?--seconds needs a number}"; shift 2 ;;
    --cables) cables="${2:?--cables needs a list}"; shift 2 ;;
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --lockstep-cpus) cpus=(--lockstep-cpus "${2:?--lockstep-cpus needs 1 or 2}"); shift 2 ;;
    --no-record) record=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "bench-lockstep.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $seconds =~ ^[0-9]+$ && $seconds -ge 1 && $seconds -le 600 ]] \
  || { echo "bench-lockstep.sh: --seconds $seconds: a whole number in 1..600" >&2; exit 2; }
out="${out:-runs/bench-lockstep-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out"
if ! cargo build --release --quiet --workspace --bins; then
  echo "bench-lockstep.sh: build failed" >&2
  exit 1
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"
printf '%-6s %14s %13s %14s %7s %15s %16s %9s\n' cables "tick wall (us)" "CPU p50 (us)" "wall p50 (us)" ratio "cycle CPU (us)" "sim s per wall s" "hand-off"
for m in $cables; do
  [[ $m =~ ^[0-9]+$ && $m -ge 6 && $m -le 16 ]] || { echo "bench-lockstep.sh: --cables: $m is not in 6..16" >&2; exit 2; }
  length=2.0; (( m >= 14 )) && length=2.3
  cfg="$out/hover-$m.toml"
  block=$("$bin"/acts-formation make --cables "$m" --length "$length")
  # The hover with its [system.formation] section replaced by the one made for M cables.
  awk -v block="$block" '
    /^\[system\.formation\]/ { print block; skip = 1; next }
    skip && /^\[/ { skip = 0 }
    !skip { print }' config/hover.toml > "$cfg"
  (( record )) || printf '\n[monitor]\nrecord = false\n' >> "$cfg"
  dir="$out/m$m"
  "$bin"/acts-launch --config "$cfg" --mode lockstep --duration "$seconds" --out "$dir" --quiet "${cpus[@]}" \
    > "$dir.txt" 2>&1 </dev/null || { echo "bench-lockstep.sh: m = $m failed; see $dir.txt" >&2; exit 1; }
  python3 - "$dir/report.json" "$m" "$seconds" "$dir.txt" <<'PY'
import json, re, sys
r = json.load(open(sys.argv[1]))
p = r["lockstep_pace"]
wall = re.search(r"done in ([0-9.]+) s wall", open(sys.argv[4]).read())
speed = float(sys.argv[3]) / float(wall.group(1)) if wall else float("nan")
spin = "spin_hand_off" in r["processes"]["plant"].get("rt_options", [])
print(f"{sys.argv[2]:<6} {p['tick_wall_us']:14.1f} {p['compute_cpu_sum_p50_us']:13.1f} {p['compute_sum_p50_us']:14.1f} {p['ratio']:7.2f} {p['cycle_cpu_sum_p50_us']:15.1f} {speed:16.2f} {'spin' if spin else 'sleep':>9}")
PY
done
