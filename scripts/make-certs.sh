#!/usr/bin/env bash
# The certificates of one split session's mutual TLS (scripts/launch.sh --tls DIR):
#   scripts/make-certs.sh [--out DIR] [--host NAME_OR_IP]... [--days N]
# Makes a certificate authority of the session's own (DIR/ca.pem, DIR/ca.key) and signs a
# certificate for each side with it: DIR/vehicle.{pem,key} and DIR/station.{pem,key}. Each
# names every --host (default: localhost and 127.0.0.1): give the addresses the other side
# dials. Copy ca.pem and the station's pair to the station, ca.pem and the vehicle's pair to
# the vehicle; keep ca.key offline. Default DIR: certs/ (ignored by git: never commit keys).
set -euo pipefail
usage() { sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; }
out=certs days=365 hosts=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --host) hosts+=("${2:?--host needs a name or an IP address}"); shift 2 ;;
    --days) days="${2:?--days needs a number}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "make-certs.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $days =~ ^[1-9][0-9]*$ ]] || { echo "make-certs.sh: --days $days: a positive number" >&2; exit 2; }
command -v openssl >/dev/null || { echo "make-certs.sh: openssl not found" >&2; exit 1; }
[[ ${#hosts[@]} -gt 0 ]] || hosts=(localhost 127.0.0.1)
san=""
for h in "${hosts[@]}"; do
  if [[ $h =~ ^[0-9.]+$ || $h == *:* ]]; then san+="IP:$h,"; else san+="DNS:$h,"; fi
done
san="${san%,}"
mkdir -p "$out"
chmod 700 "$out"
umask 077
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days "$days" \
  -subj "/CN=acts session CA" -keyout "$out/ca.key" -out "$out/ca.pem" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign" 2>/dev/null
for side in vehicle station; do
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -subj "/CN=acts $side" \
    -keyout "$out/$side.key" -out "$out/$side.csr" 2>/dev/null
  openssl x509 -req -in "$out/$side.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" \
    -CAcreateserial -days "$days" -out "$out/$side.pem" \
    -extfile <(printf 'subjectAltName=%s\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n' "$san") 2>/dev/null
  rm -f "$out/$side.csr"
done
rm -f "$out/ca.srl"
chmod 644 "$out"/*.pem
echo "certificates for ${hosts[*]} in $out/: ca.pem, vehicle.{pem,key}, station.{pem,key} (ca.key: keep it offline)"
