#!/usr/bin/env bash
# Run the paper's experiments (section 5) through all processes in lockstep and judge them:
#   scripts/evaluate.sh [--out DIR] [--no-figures] [--mode lockstep|realtime] [CONFIG...]
# Default CONFIGs: hover, translation (5.1.1), rotation (5.1.2), disturbances (5.2). Each session
# goes to DIR/<scenario>/ (report, logs, recording, figures/); then one table:
#   scenario | goal reached | time | min clearance | tension range | max orientation error |
#   DIB-active time | verdict
# followed by every missed mark. Exits non-zero if any scenario misses a mark (its [marks]) or
# does not complete. DIR defaults to runs/evaluate-<time>. --mode realtime runs them on the wall
# clock instead (as a hardware-in-the-loop session would; ~4 min for the four).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin="${CARGO_TARGET_DIR:-target}/release"
usage() { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; }
out="" figures=1 mode=lockstep configs=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --no-figures) figures=0; shift ;;
    --mode)
      mode="${2:?--mode needs lockstep or realtime}"; shift 2
      [[ $mode == lockstep || $mode == realtime ]] || { echo "evaluate.sh: --mode $mode: lockstep or realtime" >&2; exit 2; } ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "evaluate.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
    *) configs+=("$1"); shift ;;
  esac
done
[[ ${#configs[@]} -gt 0 ]] || configs=(config/hover.toml config/translation.toml config/rotation.toml config/disturbances.toml)
for c in "${configs[@]}"; do
  [[ -f "$c" ]] || { echo "evaluate.sh: no config file $c" >&2; exit 2; }
done
out="${out:-runs/evaluate-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out"
if ! cargo build --release --quiet --workspace --bins; then
  echo "evaluate.sh: build failed" >&2
  exit 1
fi
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"
n=${#configs[@]} i=0 dirs=()
for c in "${configs[@]}"; do
  i=$((i + 1))
  name="$(basename "$c" .toml)"
  dir="$out/$name"
  dirs+=("$dir")
  echo "[$i/$n] $name ($c)"
  # The launcher's progress bar and status lines go to the terminal (stderr), its report to
  # DIR/<scenario>.txt. A failed session still leaves its report (or none): the table says.
  if ! "$bin"/acts-launch --config "$c" --mode "$mode" --out "$dir" > "$out/$name.txt" \
      </dev/null; then
    echo "      session failed; see $dir/logs/"
  fi
  if [[ $figures -eq 1 && -f "$dir/session.mcap" ]]; then
    "$bin"/acts-report "$dir/session.mcap" > /dev/null 2>&1 \
      || echo "      figures failed: $bin/acts-report $dir/session.mcap"
  fi
done
echo
status=0
"$bin"/acts-evaluate "${dirs[@]}" | tee "$out/evaluation.txt" || status=$?
echo "figures: $out/<scenario>/figures/   table: $out/evaluation.txt"
exit $status
