#!/bin/bash
# The image's HEALTHCHECK (docker/Dockerfile): readiness, GET /readyz on the metrics port. That port
# speaks plain HTTP whether gRPC and the gateway use TLS or not, and needs no token, so one check
# fits every setup. It follows BAILANDO_METRICS_LISTEN (the image sets 0.0.0.0:9090; a wildcard
# or empty host is asked on 127.0.0.1). Without a metrics port (BAILANDO_METRICS_LISTEN=""), it asks
# gRPC health with bailando-client instead, which works for a plaintext server only.
#
# Usage: healthcheck.sh [readyz|livez]   (default readyz; livez: the process answers, model or not)
# Prints the server's answer. Exit 0 healthy, 1 not (the codes Docker and podman expect).
# bash for /dev/tcp: the image has no HTTP client, and needs none.
set -u
probe=${1:-readyz}
case "$probe" in readyz | livez) ;; *) echo "healthcheck: unknown probe '$probe'" >&2; exit 1 ;; esac
# The server's own default when the variable is unset (service/config/server_config.h).
metrics=${BAILANDO_METRICS_LISTEN-127.0.0.1:9090}

if [ -z "$metrics" ]; then
  if [ -n "${BAILANDO_TLS_CERT_FILE:-}" ]; then
    echo "healthcheck: TLS without a metrics port: set BAILANDO_METRICS_LISTEN for the probe" >&2
    exit 1
  fi
  listen=${BAILANDO_LISTEN:-0.0.0.0:50051}
  exec bailando-client --server "127.0.0.1:${listen##*:}" --health >/dev/null 2>&1 || exit 1
fi

port=${metrics##*:}
host=${metrics%:*}
host=${host#\[}
host=${host%\]}
case "$host" in "" | 0.0.0.0 | ::) host=127.0.0.1 ;; esac

if ! exec 3<>"/dev/tcp/$host/$port"; then
  echo "healthcheck: nothing listens on $host:$port (BAILANDO_METRICS_LISTEN)" >&2
  exit 1
fi
printf 'GET /%s HTTP/1.0\r\nHost: localhost\r\n\r\n' "$probe" >&3
# Status line, headers, blank line, then the one-line body ("ok", or "not ready: <why>").
IFS=' ' read -r -t 4 _ status _ <&3 || status=none
while IFS= read -r -t 4 line <&3 && [ "${line%$'\r'}" != "" ]; do :; done
IFS= read -r -t 4 body <&3 || true
exec 3<&-
echo "$probe: HTTP $status ${body:-}"
[ "$status" = 200 ]
