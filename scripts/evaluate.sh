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
#   scripts/evaluate.sh --suite [--seeds N] [--first K] [--jobs J] [--keep-recordings] [--out DIR]
# The generated suite: N seeded scenes (default 14; the families forest, gap, window, ceiling,
# corridor, columns, mixed take turns) written to DIR/<family>-<seed>.toml, each run in
# lockstep into DIR/<family>-<seed>/, J at once (default 2); then the pass rate per family and
# every failing scene with its missed marks. Exits non-zero below a 95 % pass rate. A passing
# scene's recording (~170 MB) is deleted once it has passed, its report kept; a failing
# scene keeps its recording. --keep-recordings keeps them all.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# The binaries cargo builds (CARGO_TARGET_DIR when set).
bin="${CARGO_TARGET_DIR:-$root/target}/release"
usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; }
out="" figures=1 mode=lockstep configs=() suite=0 seeds=14 first=0 jobs=2 keep=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --no-figures) figures=0; shift ;;
    --suite) suite=1; shift ;;
    --seeds) seeds="${2:?--seeds needs a count}"; shift 2 ;;
    --first) first="${2:?--first needs a seed}"; shift 2 ;;
    --jobs) jobs="${2:?--jobs needs a count}"; shift 2 ;;
    --keep-recordings) keep=1; shift ;;
    --mode)
      mode="${2:?--mode needs lockstep or realtime}"; shift 2
      [[ $mode == lockstep || $mode == realtime ]] || { echo "evaluate.sh: --mode $mode: lockstep or realtime" >&2; exit 2; } ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "evaluate.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
    *) configs+=("$1"); shift ;;
  esac
done
if [[ $suite -eq 1 ]]; then
  [[ ${#configs[@]} -eq 0 ]] || { echo "evaluate.sh: --suite takes no CONFIG" >&2; exit 2; }
  for v in "$seeds" "$first" "$jobs"; do
    [[ $v =~ ^[0-9]+$ ]] || { echo "evaluate.sh: --seeds, --first and --jobs take whole numbers, not $v" >&2; exit 2; }
  done
  [[ $jobs -ge 1 ]] || { echo "evaluate.sh: --jobs must be at least 1" >&2; exit 2; }
  out="${out:-runs/suite-$(date +%Y%m%d-%H%M%S)}"
  mkdir -p "$out"
  if ! cargo build --release --quiet --workspace --bins; then
    echo "evaluate.sh: build failed" >&2
    exit 1
  fi
  export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git rev-parse --short HEAD 2>/dev/null || echo unknown)}"
  "$bin"/acts-suite generate --seeds "$seeds" --first "$first" --out "$out" > "$out/scenes.txt"
  echo "suite: $seeds scene(s) in $out, $jobs at a time"
  export bin out keep
  run_scene() {
    local c="$1" name dir start verdict
    name="$(basename "$c" .toml)" dir="$out/$name" start=$SECONDS
    "$bin"/acts-launch --config "$c" --mode lockstep --out "$dir" --quiet > "$out/$name.txt" \
      2> "$out/$name.log" </dev/null || true
    verdict="$(sed -n 's/.*"verdict": "\([a-z]*\)".*/\1/p' "$dir/report.json" 2>/dev/null | tail -1)"
    # Two hundred recordings fill ~34 GB: keep those of the scenes to look at.
    if [[ $verdict == pass && $keep -eq 0 ]]; then
      rm -f "$dir/session.mcap"
    fi
    echo "  $name: ${verdict:-no report} ($((SECONDS - start)) s)"
  }
  export -f run_scene
  xargs -P "$jobs" -I{} bash -c 'run_scene "$@"' _ {} < "$out/scenes.txt"
  echo
  status=0
  "$bin"/acts-suite summarize "$out" | tee "$out/summary.md" || status=$?
  echo "scenes: $out/<family>-<seed>.toml   sessions: $out/<family>-<seed>/   table: $out/summary.md"
  exit $status
fi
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
