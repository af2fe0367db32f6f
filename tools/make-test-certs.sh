#!/usr/bin/env bash
# Regenerates tests/data/tls: a test CA, a server certificate for localhost / 127.0.0.1 and a
# client certificate, all signed by that CA, valid for 100 years. FOR TESTS ONLY: the private keys
# are in the repository.
#
# Usage: tools/make-test-certs.sh [OUT_DIR]   (default tests/data/tls; needs the openssl CLI)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-tests/data/tls}
mkdir -p "$OUT"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
DAYS=36500
openssl req -x509 -newkey rsa:2048 -nodes -days "$DAYS" -subj "/CN=bailando test CA" \
  -keyout "$OUT/ca.key" -out "$OUT/ca.pem" 2>/dev/null
issue() {  # issue NAME SUBJECT EXTENSIONS
  openssl req -newkey rsa:2048 -nodes -subj "$2" -keyout "$OUT/$1.key" -out "$TMP/$1.csr" 2>/dev/null
  printf '%s\n' "$3" > "$TMP/$1.ext"
  openssl x509 -req -in "$TMP/$1.csr" -CA "$OUT/ca.pem" -CAkey "$OUT/ca.key" -CAcreateserial \
    -CAserial "$TMP/ca.srl" -days "$DAYS" -extfile "$TMP/$1.ext" -out "$OUT/$1.pem" 2>/dev/null
}
issue server "/CN=localhost" "subjectAltName=DNS:localhost,IP:127.0.0.1
extendedKeyUsage=serverAuth"
issue client "/CN=bailando test client" "extendedKeyUsage=clientAuth"
rm -f "$OUT/ca.key"  # nothing else is signed with it
echo "make-test-certs: wrote $OUT/{ca.pem,server.pem,server.key,client.pem,client.key}"
