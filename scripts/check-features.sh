#!/usr/bin/env bash
# Checks that `cargo build` and `cargo test` resolve the same features for every dependency they
# share. When a dev-dependency turns on a feature that the normal build lacks, the binaries that
# launch.sh builds after the tests recompile that crate and everything above it (zenoh, rapier,
# iceoryx2: minutes on 2 cores). The fix: name the feature in processes/kit/Cargo.toml.
#   scripts/check-features.sh        exit 1 and the differing crates when there are any
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
[[ ${1:-} == -h || ${1:-} == --help ]] && { sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0; }
target=$(rustc -vV | sed -n 's/^host: //p')
tree() {
  cargo tree --workspace -e "$1" --prefix none -f '{p}|{f}' --target "$target" |
    sed 's/ (\*)$//' | grep -v '(/' | sort -u
}
normal=$(tree normal)
with_dev=$(tree normal,dev)
# Every crate of the normal build is in the test build: a line of the first that the second
# lacks is a crate whose features differ.
diff_lines=$(comm -23 <(printf '%s\n' "$normal") <(printf '%s\n' "$with_dev"))
if [[ -n $diff_lines ]]; then
  echo "check-features: cargo build and cargo test resolve different features for:" >&2
  while IFS='|' read -r pkg feats; do
    echo "  $pkg: build [$feats], test [$(printf '%s\n' "$with_dev" | sed -n "s/^${pkg//./\\.}|//p")]" >&2
  done <<< "$diff_lines"
  echo "name the test build's features in processes/kit/Cargo.toml (see the comment there)" >&2
  exit 1
fi
echo "check-features: cargo build and cargo test share one feature set"
