#!/usr/bin/env bash
# Both sides of a split session on this machine, joined only through Zenoh on loopback:
#   scripts/remote-demo.sh [--config FILE] [--delay-ms D] [--jitter-ms J] [--loss P]
#                          [--duration S] [--port N] [--out DIR] [--cut-at S --cut-for S] [--tls]
# The vehicle side (generator, controller, plant, monitor, bridge) and the station (haptic
# process with its driver, bridge) run in realtime as two sessions, each with its own
# iceoryx2 prefix, so that they share no shared memory (checked in /proc/<pid>/maps while they
# run). Each bridge delays (D ms, +-J ms) and drops (P) what it receives: the round trip gets
# 2 D. --cut-at S --cut-for T stops the station's bridge (SIGSTOP) S s into the session for T
# s: the link goes silent, the vehicle holds, the force fades, then it resumes. --tls: mutual
# TLS with certificates made for this run in DIR/certs (scripts/make-certs.sh).
# Default: config/translation.toml. Sessions: DIR/vehicle/ (report) and DIR/station/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; }
config=config/translation.toml link=() port=7447 out="" duration=() cut_at="" cut_for="" tls=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --delay-ms|--jitter-ms|--loss) link+=("$1" "${2:?$1 needs a value}"); shift 2 ;;
    --duration) duration=(--duration "${2:?--duration needs seconds}"); shift 2 ;;
    --port) port="${2:?--port needs a number}"; shift 2 ;;
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --cut-at) cut_at="${2:?--cut-at needs seconds}"; shift 2 ;;
    --cut-for) cut_for="${2:?--cut-for needs seconds}"; shift 2 ;;
    --tls) tls=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "remote-demo.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ -z $cut_at || -n $cut_for ]] || { echo "remote-demo.sh: --cut-at needs --cut-for" >&2; exit 2; }
if ! cargo build --release --quiet --workspace --bins; then
  echo "remote-demo.sh: build failed" >&2
  exit 1
fi
bin="${CARGO_TARGET_DIR:-$root/target}/release"
export ACTS_GIT_REV="${ACTS_GIT_REV:-$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)}"
out="${out:-runs/remote-$(date +%s)}"
mkdir -p "$out"
id=$$
vs="rv${id}" ss="rs${id}" name="demo${id}"
# The link flags only when given: otherwise the config's [link] holds.
common=(--config "$config" --mode realtime "${duration[@]}" --quiet --link "$name" "${link[@]}")
scheme=tcp
if [[ -n $tls ]]; then
  scripts/make-certs.sh --out "$out/certs" >/dev/null
  common+=(--tls "$out/certs")
  scheme=quic
  echo "link: mutual TLS, certificates in $out/certs"
fi
"$bin/acts-launch" "${common[@]}" --role vehicle --session "$vs" --out "$out/vehicle" \
  --listen "$scheme/127.0.0.1:$port" > "$out/vehicle.out" 2>&1 &
vehicle=$!
trap 'kill "$vehicle" 2>/dev/null || true' EXIT
sleep 0.5
"$bin/acts-launch" "${common[@]}" --role station --session "$ss" --out "$out/station" \
  --connect "$scheme/127.0.0.1:$port" > "$out/station.out" 2>&1 &
station=$!

# Each side's processes map only their own session's segments.
pids_of() { pgrep -f -- "--session $1( |$)" || true; }
sleep 3
shared=0 checked=0
for p in $(pids_of "$vs"); do
  checked=$((checked + 1))
  grep -q "acts_${ss}_" "/proc/$p/maps" 2>/dev/null && shared=$((shared + 1))
done
for p in $(pids_of "$ss"); do
  checked=$((checked + 1))
  grep -q "acts_${vs}_" "/proc/$p/maps" 2>/dev/null && shared=$((shared + 1))
done
if [[ $shared -eq 0 ]]; then
  echo "shared memory: none shared between the sides ($checked processes checked)"
else
  echo "shared memory: $shared process(es) map the other side's segments" >&2
fi
if [[ -n $cut_at ]]; then
  sleep "$(awk -v a="$cut_at" 'BEGIN { s = a - 3; print (s > 0 ? s : 0) }')"
  b=$(pgrep -f -- "acts-bridge.*--session $ss( |$)" | head -1)
  echo "cutting the link for $cut_for s (SIGSTOP to the station's bridge, pid $b)"
  kill -STOP "$b"; sleep "$cut_for"; kill -CONT "$b"
  echo "link restored"
fi
status=0
wait "$station" || status=$?
wait "$vehicle" || status=$?
trap - EXIT
cat "$out/vehicle.out"
tail -n 2 "$out/station.out"
[[ $shared -eq 0 ]] || status=1
exit "$status"
