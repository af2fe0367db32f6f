#!/usr/bin/env bash
# End-to-end test of the container image on a fresh Debian 12 machine, with podman: installs and
# configures podman, builds the base image (debootstrap) if missing and the image, then runs it:
# probes and the HEALTHCHECK (plaintext and TLS), a dance over the published port checked against
# the offline generator (features and audio), the web page and the HTTP gateway, memory under
# load, a model version copied into the mounted repository of a running server (reload), SIGTERM
# drain during a stream, and the two-replica nginx setup of docker/compose.yaml. Cleans up its
# containers and networks; keeps the images (a cache).
#
# Usage: docker/test.sh [STEP...]     (as root; default: every step, in order)
#   steps: setup base image run scale
#   (run and scale need the image; `image` needs the base; each step's prerequisites must exist)
# Env:
#   BAILANDO_DOCKER_CACHE   scratch, logs, base rootfs cache (default /var/tmp/bailando-docker)
#   BAILANDO_DOCKER_SOURCE  what the image is built from: worktree (default: tracked + untracked,
#                           not ignored files) or a git revision such as HEAD (committed files only)
#   BAILANDO_TEST_MODEL_CONFIG  when models/demo/ is absent from the source, the test bakes in a
#                           seeded random model of this config (default configs/cc_motion_gpt.json,
#                           the original Bailando architecture)
#   BASE_IMAGE, BAILANDO_IMAGE, BAILANDO_BUILD_IMAGE, BAILANDO_NOMODEL_IMAGE, BAILANDO_LB_IMAGE
#                           image names (defaults below)
#   BAILANDO_TEST_PORT      first of ten host ports on 127.0.0.1 (default 15051)
# Exit 0 when every check passed; 1 otherwise (the failing check is printed last).
# shellcheck disable=SC2317  # main exits itself (see its end); shellcheck then calls every function unreachable
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
CACHE=${BAILANDO_DOCKER_CACHE:-/var/tmp/bailando-docker}
SOURCE=${BAILANDO_DOCKER_SOURCE:-worktree}
MODEL_CONFIG=${BAILANDO_TEST_MODEL_CONFIG:-configs/cc_motion_gpt.json}
BASE_IMAGE=${BASE_IMAGE:-localhost/bailando-base:bookworm}
IMAGE=${BAILANDO_IMAGE:-localhost/bailando:latest}
BUILD_IMAGE=${BAILANDO_BUILD_IMAGE:-localhost/bailando-build:latest}        # the build stage
NOMODEL_IMAGE=${BAILANDO_NOMODEL_IMAGE:-localhost/bailando-nomodel:latest}  # runtime-base
LB_IMAGE=${BAILANDO_LB_IMAGE:-localhost/bailando-lb:latest}
GRPC_PORT=${BAILANDO_TEST_PORT:-15051}
METRICS_PORT=$((GRPC_PORT + 1))
LB_PORT=$((GRPC_PORT + 2))
MOUNTED_PORT=$((GRPC_PORT + 3))
MOUNTED_METRICS_PORT=$((GRPC_PORT + 4))
GATEWAY_PORT=$((GRPC_PORT + 5))          # the main server's HTTP/JSON gateway and web page
RELOAD_METRICS_PORT=$((GRPC_PORT + 6))   # the repository server (reload)
RELOAD_GATEWAY_PORT=$((GRPC_PORT + 7))
TLS_PORT=$((GRPC_PORT + 8))              # the TLS server (HEALTHCHECK over TLS)
TLS_METRICS_PORT=$((GRPC_PORT + 9))
REFERENCE_MODEL=$ROOT/tests/data/bailando-tiny   # the original code's checkpoints (tests/data)
IMAGE_MODEL=/opt/bailando/models/demo/1         # the baked-in model: version 1 of "demo"

NAME=bailando-test                # container name prefix and compose project name
CONTEXT=$CACHE/context            # staged build context
RUN_DIR=$CACHE/run                # this run's inputs and outputs, mounted at /work
SUMMARY=$CACHE/summary.txt
# The reference data's agreement criterion (max |diff| <= 1e-4 x max |joint|). Server and offline
# generator run the same code on the same machine: only float summation order (batching, chunked
# decode) may differ, which measured ~2e-7 relative here.
JOINTS_REL_TOL=1e-4
DRAIN_TIMEOUT_S=25                # as in docker/compose.yaml
STOP_TIMEOUT_S=30
CLIP_SECONDS=20                   # synthetic song length; the paced drain stream lasts this long
# Concurrent streams (batching, memory, scale-out) use the song's first SHORT_FRAMES feature frames
# (7.5 fps): on 2 shared cores a full-size model needs minutes per 20 s stream.
SHORT_FRAMES=40

# OPENBLAS_* of the host (e.g. OPENBLAS_CORETYPE) go into every container, so that the server and
# the offline generator run the same BLAS kernels as the host's tests.
OPENBLAS_ENV=()
while IFS= read -r name; do OPENBLAS_ENV+=(-e "$name"); done < <(compgen -e | grep '^OPENBLAS_' || true)

T0=$(date +%s)
log() { printf '[%s +%4ss] %s\n' "$(date +%H:%M:%S)" "$(($(date +%s) - T0))" "$*" >&2; }
fail() { log "FAIL: $*"; exit 1; }
# Figures for the final report, also kept in $SUMMARY.
record() { printf '%s\n' "$*" >>"$SUMMARY"; log "$*"; }
human() { numfmt --to=si --suffix=B "$1"; }  # MB = 10^6 B, as podman prints sizes
mib() { echo $(($1 / 1048576)); }

in_image() {  # in_image [podman run options...] -- COMMAND...: a one-off container of $IMAGE
  local opts=()
  while [ "$1" != "--" ]; do opts+=("$1"); shift; done
  shift
  # --no-healthcheck: a one-off command, not a server (and podman would look for systemd timers).
  podman run --rm --no-healthcheck "${OPENBLAS_ENV[@]}" -v "$RUN_DIR:/work" "${opts[@]}" \
    --entrypoint "$1" "$IMAGE" "${@:2}"
}
client() {  # client ARGS...: bailando-client from the image on the host network (published ports)
  in_image --network=host -- bailando-client "$@"
}
compare() { /usr/bin/python3 "$ROOT/docker/compare_npy.py" "$@"; }
metric() {  # metric URL NAME: the value of an unlabelled Prometheus sample
  curl -fsS "$1" | awk -v n="$2" '$1 == n {print $2}'
}

# --------------------------------------------------------------------------------------------
step_setup() {
  log "setup: host packages"
  # podman + runc (the OCI runtime that works here), debootstrap for the base image, netavark +
  # aardvark-dns so that compose service names resolve between containers (the CNI backend has
  # no DNS), iptables (netavark programs the container networks with it: without it "netavark:
  # No such file or directory" and no container starts), podman-compose (Debian 12 has 1.0.3),
  # numpy for comparing results, curl for metrics and the gateway, openssl for the test
  # certificates of the TLS check (tools/make-test-certs.sh).
  local packages=(podman runc debootstrap netavark aardvark-dns iptables podman-compose
    python3-numpy curl ca-certificates openssl) missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    log "setup: apt-get install ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi

  # This machine's container facts: the kernel refuses the rlimits podman sets by default, there
  # is no systemd to manage cgroups, runc is the runtime. netavark gives the DNS compose needs.
  local conf=/etc/containers/containers.conf settings
  settings=$(cat <<'EOF'
# Written by docker/test.sh (bailando).
[containers]
default_ulimits = []

[engine]
cgroup_manager = "cgroupfs"
runtime = "runc"

[network]
network_backend = "netavark"
EOF
)
  if [ ! -e "$conf" ]; then
    mkdir -p /etc/containers
    printf '%s\n' "$settings" >"$conf"
    log "setup: wrote $conf"
  elif ! grep -q '^default_ulimits = \[\]' "$conf"; then
    # Someone else's file: leave it alone and override through a drop-in (podman >= 4 reads them).
    mkdir -p /etc/containers/containers.conf.d
    printf '%s\n' "$settings" >/etc/containers/containers.conf.d/50-bailando.conf
    log "setup: wrote /etc/containers/containers.conf.d/50-bailando.conf"
  fi
  # A bridge left by podman's CNI backend (used before netavark was configured) keeps a route for
  # the same 10.88.0.0/16 ahead of netavark's podman0, and published ports then time out. It is
  # removed only while no container is attached to it.
  if ip link show cni-podman0 >/dev/null 2>&1 && [ -z "$(ip link show master cni-podman0)" ]; then
    ip link delete cni-podman0
    log "setup: removed the stale CNI bridge cni-podman0"
  fi
  local backend
  backend=$(podman info --format '{{.Host.NetworkBackend}}')
  [ "$backend" = netavark ] || fail "podman uses the $backend network backend (containers made with CNI exist?); compose DNS needs netavark"
  log "setup: $(podman --version), runtime $(podman info --format '{{.Host.OCIRuntime.Name}}'), cgroups $(podman info --format '{{.Host.CgroupManager}}'), network $backend"
}

# --------------------------------------------------------------------------------------------
step_base() {
  local start=$SECONDS
  if podman image exists "$BASE_IMAGE"; then
    log "base: $BASE_IMAGE present (cached)"
  else
    "$ROOT/docker/build-base.sh" "$BASE_IMAGE"
    record "base image build (debootstrap + import): $((SECONDS - start)) s"
  fi
  record "base image size: $(human "$(podman image inspect --format '{{.Size}}' "$BASE_IMAGE")")"
  # Smoke test of the runtime configuration on the base image.
  podman run --rm "$BASE_IMAGE" true || fail "podman cannot run a container (see setup)"
}

# --------------------------------------------------------------------------------------------
stage_context() {
  # The image is built from a copy: other work in the checkout can go on during a long build,
  # and the test model (when there is no models/demo/) is added to the copy, not to the checkout.
  rm -rf "$CONTEXT"
  mkdir -p "$CONTEXT"
  if [ "$SOURCE" = worktree ]; then
    (cd "$ROOT" && git ls-files -z -co --exclude-standard |
      while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done |
      tar --null -T - -c) | tar -x -C "$CONTEXT"
  else
    git -C "$ROOT" archive "$SOURCE" | tar -x -C "$CONTEXT"
  fi
  log "image: build context staged from $SOURCE ($(du -sh "$CONTEXT" | cut -f1))"
}

build() {  # build TARGET TAG [extra podman build args...]
  local target=$1 tag=$2
  shift 2
  # --format docker keeps HEALTHCHECK (OCI image configs have no such field); --network=host is
  # how builds reach the Debian archive here.
  podman build --format docker --network=host --target "$target" -t "$tag" \
    --build-arg BASE_IMAGE="$BASE_IMAGE" -f "$CONTEXT/docker/Dockerfile" "$@" "$CONTEXT" \
    >>"$CACHE/build.log" 2>&1 || { tail -40 "$CACHE/build.log" >&2; fail "podman build --target $target"; }
}

step_image() {
  podman image exists "$BASE_IMAGE" || fail "no $BASE_IMAGE: run the base step"
  stage_context
  : >"$CACHE/build.log"
  local start=$SECONDS
  log "image: build stage (compiles the project; log: $CACHE/build.log)"
  build build "$BUILD_IMAGE"
  local build_s=$((SECONDS - start))
  log "image: runtime stage without model"
  build runtime-base "$NOMODEL_IMAGE"

  local model_note
  if [ -f "$CONTEXT/models/demo/config.json" ]; then
    model_note="models/demo/ of the source"
  else
    # No demo model yet: a seeded random model of the real architecture, written by the image's
    # own `bailando init-model` (so the test needs no host build).
    model_note="init-model $MODEL_CONFIG --seed 1 (models/demo/ absent from the source)"
    log "image: $model_note"
    mkdir -p "$CONTEXT/models"
    podman run --rm --no-healthcheck "${OPENBLAS_ENV[@]}" --user 0 -v "$CONTEXT:/ctx" --entrypoint bailando \
      "$NOMODEL_IMAGE" init-model --config "/ctx/$MODEL_CONFIG" --seed 1 --out /ctx/models/demo \
      || fail "bailando init-model"
    chmod -R a+rX "$CONTEXT/models/demo"
  fi
  log "image: runtime stage with the model ($model_note)"
  build runtime "$IMAGE"
  local total_s=$((SECONDS - start))
  record "image build (build stage incl. compile): $build_s s; all stages: $total_s s"
  record "model baked in: $model_note, $(du -sh "$CONTEXT/models/demo" | cut -f1)"
  for tag in "$BUILD_IMAGE" "$NOMODEL_IMAGE" "$IMAGE"; do
    record "image size $tag: $(human "$(podman image inspect --format '{{.Size}}' "$tag")")"
  done

  log "image: build tag for docker/compose.yaml's balancer"
  podman build --network=host --build-arg BASE_IMAGE="$BASE_IMAGE" -t "$LB_IMAGE" \
    "$CONTEXT/docker/nginx" >>"$CACHE/build.log" 2>&1 || fail "podman build docker/nginx"
}

# --------------------------------------------------------------------------------------------
check_image_config() {
  local user ports health stop
  user=$(podman image inspect --format '{{.Config.User}}' "$IMAGE")
  ports=$(podman image inspect --format '{{range $p, $_ := .Config.ExposedPorts}}{{$p}} {{end}}' "$IMAGE")
  health=$(podman image inspect --format '{{if .Config.Healthcheck}}{{join .Config.Healthcheck.Test " "}}{{end}}' "$IMAGE")
  stop=$(podman image inspect --format '{{.Config.StopSignal}}' "$IMAGE")
  log "image config: user=$user ports=[$ports] stopsignal=$stop healthcheck=[$health]"
  case "$user" in 0 | 0:* | root* | "") fail "image runs as root" ;; esac
  [[ "$ports" == *50051/tcp* && "$ports" == *9090/tcp* && "$ports" == *8080/tcp* ]] \
    || fail "image does not expose 50051, 9090 and 8080"
  [[ "$health" == *healthcheck.sh*readyz* ]] || fail "image has no HEALTHCHECK with the readiness probe"
  [ "$stop" = SIGTERM ] || fail "image stop signal is '$stop'"
  # Shared libraries resolve; LibTorch's BLAS is OpenMP OpenBLAS (also checked during the build).
  podman run --rm --no-healthcheck --entrypoint /opt/bailando/check-runtime.sh "$IMAGE" >&2 || fail "check-runtime.sh"
  podman run --rm --no-healthcheck --entrypoint update-alternatives "$IMAGE" \
    --query "libblas.so.3-$(uname -m)-linux-gnu" | grep -E '^(Value|Best):' >&2
}

# podman 4.3 logs that it cannot manage systemd timers for containers with a HEALTHCHECK (there
# is no systemd here; the test runs the check itself with `podman healthcheck run`).
no_timer_noise() { "$@" 2> >(grep -v 'unable to get systemd connection' >&2); }

start_server() {  # start_server NAME PODMAN_RUN_ARGS...: a detached server container of $IMAGE
  local name=$1
  shift
  podman rm -f "$name" >/dev/null 2>&1 || true
  # --health-interval disable: the image's HEALTHCHECK stays, run on demand below.
  no_timer_noise podman run -d --name "$name" --health-interval disable "${OPENBLAS_ENV[@]}" "$@" "$IMAGE" >/dev/null
}

wait_serving() {  # wait_serving SERVER SECONDS: until the health probe says SERVING
  local server=$1 deadline=$((SECONDS + $2))
  until client --server "$server" --health >/dev/null 2>&1; do
    [ "$SECONDS" -lt "$deadline" ] || fail "$server not SERVING after $2 s"
    sleep 2
  done
}

batch_totals() {  # batch_totals URL: "streams-stepped steps" from the batch size histogram
  curl -fsS "$1" | awk '$1 == "bailando_batch_size_sum" {s = $2} $1 == "bailando_batch_size_count" {c = $2}
    END {print s, c}'
}

server_pid_status() {  # server_pid_status CONTAINER FIELD: a field of /proc/PID/status, in bytes
  local pid
  pid=$(podman inspect --format '{{.State.Pid}}' "$1")
  awk -v f="$2:" '$1 == f {print $2 * 1024}' "/proc/$pid/status"
}

check_mounted_model() {
  # Another model than the baked-in one, mounted read-only (docs/deployment.md): the original
  # code's checkpoints (tests/data/bailando-tiny) converted by tools/convert_bailando_checkpoint.py
  # when Debian's python3-torch is there, else a small seeded model from the image's init-model.
  local dir=$RUN_DIR/mounted-model name=bailando-mounted-test note
  rm -rf "$dir"
  if /usr/bin/python3 -c 'import torch, yaml' 2>/dev/null; then
    note="converted reference checkpoints"
    /usr/bin/python3 "$ROOT/tools/convert_bailando_checkpoint.py" --vqvae "$REFERENCE_MODEL/vqvae.pt" \
      --gpt "$REFERENCE_MODEL/gpt.pt" --config "$REFERENCE_MODEL/config.yaml" --start-codes 19,25 --name "$name" \
      --out "$dir" >&2 || fail "convert_bailando_checkpoint.py"
  else
    note="init-model tests/model/data/tiny_config.json (no python3-torch for the converter)"
    # The first "name" is the model's (later ones name the structures).
    sed "0,/\"name\": \"[^\"]*\"/s//\"name\": \"$name\"/" "$ROOT/tests/model/data/tiny_config.json" \
      >"$RUN_DIR/tiny_config.json"
    in_image -- bailando init-model --config /work/tiny_config.json --seed 1 --out /work/mounted-model \
      >&2 || fail "init-model of the tiny config"
  fi
  log "run: mounted model ($note)"
  start_server "$NAME-mounted" -p "127.0.0.1:$MOUNTED_PORT:50051" -p "127.0.0.1:$MOUNTED_METRICS_PORT:9090" \
    -v "$dir:/models/custom:ro" -e BAILANDO_MODEL_DIR=/models/custom -e BAILANDO_MODEL_REPOSITORY= \
    -e BAILANDO_DRAIN_TIMEOUT="${DRAIN_TIMEOUT_S}s" --stop-timeout "$STOP_TIMEOUT_S"
  wait_serving "127.0.0.1:$MOUNTED_PORT" 120
  client --server "127.0.0.1:$MOUNTED_PORT" --info | grep -q "^model $name " \
    || fail "the mounted-model server does not serve $name"
  in_image -v "$dir:/models/custom:ro" -- bailando generate --model /models/custom \
    --features /work/features.npy --out /work/mounted_offline_joints.npy \
    --codes-out /work/mounted_offline_codes.npy >/dev/null 2>&1 || fail "offline generate, mounted model"
  client --server "127.0.0.1:$MOUNTED_PORT" --features /work/features.npy \
    --out /work/mounted_joints.npy --codes-out /work/mounted_codes.npy --quiet || fail "client, mounted model"
  compare codes "$RUN_DIR/mounted_offline_codes.npy" "$RUN_DIR/mounted_codes.npy" >&2 \
    || fail "mounted model: codes over gRPC differ from offline"
  compare close "$RUN_DIR/mounted_offline_joints.npy" "$RUN_DIR/mounted_joints.npy" "$JOINTS_REL_TOL" >&2 \
    || fail "mounted model: joints differ"
  record "mounted model ($note): served, result identical to offline"
}

http_code() {  # http_code URL: the HTTP status of a GET (000 when nothing answers)
  curl -s -o /dev/null -w '%{http_code}' "$1" || true
}

check_probes() {  # check_probes METRICS_PORT [GATEWAY_PORT]: liveness and readiness, both 200
  local port
  for port in "$@"; do
    for probe in livez readyz healthz; do
      [ "$(http_code "http://127.0.0.1:$port/$probe")" = 200 ] || fail "/$probe on port $port is not 200 while serving"
    done
  done
  # The image's HEALTHCHECK command itself, both probes (bash /dev/tcp inside the container).
  podman exec "$NAME-server" /opt/bailando/healthcheck.sh livez >&2 || fail "healthcheck.sh livez"
  record "probes: /livez, /readyz, /healthz 200 on the metrics and gateway ports; HEALTHCHECK healthy"
}

check_web_page() {  # check_web_page GATEWAY_PORT: the page and its three.js, served by the gateway
  local base=http://127.0.0.1:$1 file page models
  page=$(curl -fsS "$base/") || fail "GET / on the gateway"
  [[ "$page" == *"<html"* ]] || fail "the gateway does not serve the web page at /"
  for file in app.js vendor/three/build/three.module.js vendor/three/build/three.core.js; do
    [ "$(http_code "$base/$file")" = 200 ] || fail "the web page's $file is not served"
  done
  models=$(curl -fsS "$base/v1/models") || fail "GET /v1/models"
  [[ "$models" == *'"name":"demo"'* ]] || fail "GET /v1/models does not list demo: $models"
  record "web page: / and three.js served by the gateway (BAILANDO_HTTP_LISTEN); GET /v1/models lists demo"
}

# The HEALTHCHECK of a TLS server with mTLS: it asks the metrics port (plain HTTP), so it is
# healthy where a plaintext gRPC probe cannot even connect.
check_tls_health() {
  local tls=$RUN_DIR/tls name=$NAME-tls deadline=$((SECONDS + 120))
  "$ROOT/tools/make-test-certs.sh" "$tls" >&2 || fail "tools/make-test-certs.sh"
  chmod a+r "$tls"/*  # the image's user reads them (test keys only)
  log "run: TLS + mTLS server, HEALTHCHECK"
  start_server "$name" -p "127.0.0.1:$TLS_PORT:50051" -p "127.0.0.1:$TLS_METRICS_PORT:9090" \
    -v "$tls:/secrets:ro" -e BAILANDO_TLS_CERT_FILE=/secrets/server.pem \
    -e BAILANDO_TLS_KEY_FILE=/secrets/server.key -e BAILANDO_TLS_CLIENT_CA_FILE=/secrets/ca.pem
  until no_timer_noise podman healthcheck run "$name" >/dev/null 2>&1; do
    [ "$SECONDS" -lt "$deadline" ] || fail "the TLS server's HEALTHCHECK never turned healthy"
    sleep 2
  done
  if client --server "127.0.0.1:$TLS_PORT" --health >/dev/null 2>&1; then
    fail "a plaintext health probe reached the TLS server"
  fi
  in_image --network=host -v "$tls:/secrets:ro" -- bailando-client --server "localhost:$TLS_PORT" \
    --health --tls --ca /secrets/ca.pem --cert /secrets/client.pem --key /secrets/client.key >&2 \
    || fail "mTLS health probe"
  record "TLS + mTLS server: HEALTHCHECK healthy (metrics port /readyz), a plaintext gRPC probe refused"
  no_timer_noise podman rm -f "$name" >/dev/null
}

models_json_has() {  # models_json_has JSON NAME VERSION STATE: the repository lists that version so
  /usr/bin/python3 -c 'import json, sys
m = json.loads(sys.argv[1])
sys.exit(0 if any(v.get("version") == sys.argv[3] and v.get("state") == sys.argv[4]
                  for d in m.get("models", []) if d.get("name") == sys.argv[2]
                  for v in d.get("versions", [])) else 1)' "$@"
}

header_model_version() {  # header_model_version PORT AUDIO: "model:version" of a new stream's header
  # head ends the stream after its first line (the server cancels it): curl's SIGPIPE is expected.
  { curl -sN --data-binary "@$2" "http://127.0.0.1:$1/v1/generate" || true; } | head -n 1 |
    /usr/bin/python3 -c 'import json, sys
h = json.loads(sys.stdin.readline())["header"]
print("%s:%s" % (h.get("model"), h.get("modelVersion", "0")))'
}

# A model repository mounted read-only at /opt/bailando/models; a version 2 copied into it while
# the server runs: it loads (ListModels READY through GET /v1/models) and new streams take it.
check_reload() {  # check_reload AUDIO_IN_RUN_DIR (/work/...)
  local repo=$RUN_DIR/repository name=$NAME-reload gateway=http://127.0.0.1:$RELOAD_GATEWAY_PORT
  local audio=$RUN_DIR/${1#/work/} json start deadline
  rm -rf "$repo" "$RUN_DIR/staging"
  mkdir -p "$repo/demo" "$RUN_DIR/staging"
  in_image --user 0 -- cp -r "$IMAGE_MODEL" /work/repository/demo/1 || fail "copying the image's model out"
  chmod -R a+rX "$repo"
  log "run: a mounted model repository, reloaded while serving"
  start_server "$name" -p "127.0.0.1:$RELOAD_METRICS_PORT:9090" -p "127.0.0.1:$RELOAD_GATEWAY_PORT:8080" \
    -v "$repo:/opt/bailando/models:ro" -e BAILANDO_HTTP_LISTEN=0.0.0.0:8080 \
    -e BAILANDO_MODEL_POLL_INTERVAL=1s
  deadline=$((SECONDS + 300))
  until [ "$(http_code "http://127.0.0.1:$RELOAD_METRICS_PORT/readyz")" = 200 ]; do
    [ "$SECONDS" -lt "$deadline" ] || fail "the repository server never became ready"
    sleep 2
  done
  [ "$(header_model_version "$RELOAD_GATEWAY_PORT" "$audio")" = demo:1 ] || fail "a stream before the reload is not demo:1"
  # Version 2: copied next to the repository, then renamed into it (one rename: the server never
  # sees a half-copied folder).
  cp -r "$repo/demo/1" "$RUN_DIR/staging/2"
  start=$SECONDS
  mv "$RUN_DIR/staging/2" "$repo/demo/2"
  deadline=$((SECONDS + 120))
  until json=$(curl -fsS "$gateway/v1/models") && models_json_has "$json" demo 2 MODEL_VERSION_STATE_READY; do
    [ "$SECONDS" -lt "$deadline" ] || fail "version 2 never READY in GET /v1/models: ${json:-no answer}"
    sleep 1
  done
  local ready_s=$((SECONDS - start)) served
  served=$(header_model_version "$RELOAD_GATEWAY_PORT" "$audio")
  [ "$served" = demo:2 ] || fail "a new stream after the reload is served by $served, not demo:2"
  [ "$(http_code "http://127.0.0.1:$RELOAD_METRICS_PORT/readyz")" = 200 ] || fail "not ready after the reload"
  record "reload: version 2 copied into the mounted repository READY after ${ready_s} s" \
    "(BAILANDO_MODEL_POLL_INTERVAL=1s); a new stream's header says demo:2; ready throughout"
  no_timer_noise podman rm -f "$name" >/dev/null
}

step_run() {
  podman image exists "$IMAGE" || fail "no $IMAGE: run the image step"
  check_image_config
  rm -rf "$RUN_DIR"
  mkdir -p "$RUN_DIR"
  chmod 0777 "$RUN_DIR"  # the image's user (uid 10001) writes its outputs here

  log "run: a ${CLIP_SECONDS} s synthetic song, its features, the offline reference"
  in_image -- bailando synth-corpus --clips 1 --heldout 0 --seed 7 --min-seconds "$CLIP_SECONDS" \
    --max-seconds "$CLIP_SECONDS" --audio-format wav16 --out /work/corpus >/dev/null \
    || fail "bailando synth-corpus"
  local song
  song=$(cd "$RUN_DIR" && find corpus -name 'music.*' | sort | head -1)
  [ -n "$song" ] || fail "synth-corpus wrote no music file"
  in_image -- bailando features "/work/$song" --out /work/features.npy || fail "bailando features"
  local offline_start=$SECONDS
  in_image -- bailando generate --model "$IMAGE_MODEL" --features /work/features.npy \
    --out /work/offline_joints.npy --codes-out /work/offline_codes.npy || fail "bailando generate"
  record "offline generate of a ${CLIP_SECONDS} s song (one container): $((SECONDS - offline_start)) s"
  /usr/bin/python3 -c 'import sys, numpy as np; np.save(sys.argv[2], np.load(sys.argv[1])[:int(sys.argv[3])])' \
    "$RUN_DIR/features.npy" "$RUN_DIR/features_short.npy" "$SHORT_FRAMES"
  in_image -- bailando generate --model "$IMAGE_MODEL" --features /work/features_short.npy \
    --out /work/offline_short_joints.npy --codes-out /work/offline_short_codes.npy >/dev/null 2>&1 \
    || fail "bailando generate (short)"

  log "run: server container, ports $GRPC_PORT (gRPC) and $METRICS_PORT (metrics) on 127.0.0.1"
  # Locked down as deploy/k8s/deployment.yaml's securityContext: read-only root (no tmpfs
  # either), no capabilities, no privilege escalation.
  start_server "$NAME-server" -p "127.0.0.1:$GRPC_PORT:50051" -p "127.0.0.1:$METRICS_PORT:9090" \
    -p "127.0.0.1:$GATEWAY_PORT:8080" -e BAILANDO_HTTP_LISTEN=0.0.0.0:8080 \
    --read-only --read-only-tmpfs=false --cap-drop=ALL --security-opt no-new-privileges \
    -e BAILANDO_DRAIN_TIMEOUT="${DRAIN_TIMEOUT_S}s" --stop-timeout "$STOP_TIMEOUT_S"
  local up_start=$SECONDS
  wait_serving "127.0.0.1:$GRPC_PORT" 300
  record "container start to SERVING: $((SECONDS - up_start)) s"
  # The image's own HEALTHCHECK (podman runs it on demand: no systemd timers here).
  podman healthcheck run "$NAME-server" >/dev/null || fail "HEALTHCHECK reports unhealthy while SERVING"
  check_probes "$METRICS_PORT" "$GATEWAY_PORT"
  log "run: HEALTHCHECK healthy; metrics: active=$(metric "http://127.0.0.1:$METRICS_PORT/metrics" bailando_active_streams)"
  check_web_page "$GATEWAY_PORT"

  log "run: a dance over the published port, from features"
  local stream_start=$SECONDS
  client --server "127.0.0.1:$GRPC_PORT" --features /work/features.npy --out /work/grpc_joints.npy \
    --codes-out /work/grpc_codes.npy --quiet || fail "bailando-client --features"
  compare codes "$RUN_DIR/offline_codes.npy" "$RUN_DIR/grpc_codes.npy" >&2 || fail "codes over gRPC differ from offline"
  compare close "$RUN_DIR/offline_joints.npy" "$RUN_DIR/grpc_joints.npy" "$JOINTS_REL_TOL" >&2 \
    || fail "joints over gRPC differ from offline"
  record "one ${CLIP_SECONDS} s stream over gRPC (features, unpaced): $((SECONDS - stream_start)) s, codes identical to offline"

  log "run: a dance over the published port, from the audio file (featurised by the server)"
  client --server "127.0.0.1:$GRPC_PORT" --audio "/work/$song" --out /work/audio_joints.npy \
    --codes-out /work/audio_codes.npy --quiet || fail "bailando-client --audio"
  compare codes "$RUN_DIR/offline_codes.npy" "$RUN_DIR/audio_codes.npy" >&2 || fail "codes from audio differ from offline"
  compare close "$RUN_DIR/offline_joints.npy" "$RUN_DIR/audio_joints.npy" "$JOINTS_REL_TOL" >&2 \
    || fail "joints from audio differ from offline"

  # Memory for the Kubernetes requests/limits: the server's peak RSS (VmHWM) and the container
  # cgroup's peak, after 8 concurrent streams (one full batch at the default max_batch).
  log "run: 8 concurrent streams (${SHORT_FRAMES} frames each), for batching and the memory figures"
  local rss_before pids=() i load_start=$SECONDS batches_before
  rss_before=$(server_pid_status "$NAME-server" VmRSS)
  batches_before=$(batch_totals "http://127.0.0.1:$METRICS_PORT/metrics")
  for i in 1 2 3 4 5 6 7 8; do
    client --server "127.0.0.1:$GRPC_PORT" --features /work/features_short.npy --out "/work/load_$i.npy" \
      --codes-out "/work/load_codes_$i.npy" --quiet &
    pids+=($!)
  done
  for i in "${pids[@]}"; do wait "$i" || fail "a concurrent stream failed"; done
  for i in 1 2 3 4 5 6 7 8; do
    compare codes "$RUN_DIR/offline_short_codes.npy" "$RUN_DIR/load_codes_$i.npy" >/dev/null || fail "batched stream $i: codes differ"
  done
  record "8 concurrent streams of ${SHORT_FRAMES} music frames: $((SECONDS - load_start)) s wall," \
    "codes identical to offline (batched); mean batch size of their steps" \
    "$(echo "$batches_before $(batch_totals "http://127.0.0.1:$METRICS_PORT/metrics")" |
      awk '{printf "%.2f (%d steps)", ($3 - $1) / ($4 - $2), $4 - $2}')"
  local cgroup_peak
  cgroup_peak=$(podman exec "$NAME-server" cat /sys/fs/cgroup/memory/memory.max_usage_in_bytes 2>/dev/null ||
    podman exec "$NAME-server" cat /sys/fs/cgroup/memory.peak 2>/dev/null || echo 0)
  # RSS counts the mapped shared libraries (RssFile) in full; the cgroup is charged only for pages
  # it faulted in first (the image's libraries may already be cached by earlier containers).
  record "server memory (MiB): RSS after 2 single streams $(mib "$rss_before"); after 8 concurrent:" \
    "peak RSS (VmHWM) $(mib "$(server_pid_status "$NAME-server" VmHWM)")," \
    "RssAnon $(mib "$(server_pid_status "$NAME-server" RssAnon)"), RssFile $(mib "$(server_pid_status "$NAME-server" RssFile)");" \
    "cgroup peak $(mib "$cgroup_peak"); podman stats $(podman stats --no-stream --format '{{.MemUsage}}' "$NAME-server")"

  # The idle server stops at once: SIGTERM, empty drain, exit 0.
  podman logs "$NAME-server" >"$RUN_DIR/server.log" 2>&1
  local stop_start=$SECONDS exit_code
  no_timer_noise podman stop "$NAME-server" >/dev/null
  exit_code=$(podman inspect --format '{{.State.ExitCode}}' "$NAME-server")
  [ "$exit_code" = 0 ] || fail "idle server exited $exit_code on SIGTERM"
  record "idle server: podman stop -> exit 0 in $((SECONDS - stop_start)) s"
  no_timer_noise podman rm -f "$NAME-server" >/dev/null

  check_tls_health
  check_reload "/work/$song"
  check_mounted_model
  check_drain "$NAME-mounted" "$MOUNTED_PORT" "$MOUNTED_METRICS_PORT" mounted_offline
}

# SIGTERM during a stream, on the mounted (small) model's server: there the stream lasts as long
# as its paced input (~CLIP_SECONDS), whatever the load on the machine, so it must fit the drain.
check_drain() {  # check_drain CONTAINER GRPC_PORT METRICS_PORT REFERENCE_PREFIX
  local server=$1 port=$2 metrics=http://127.0.0.1:$3/metrics ref=$RUN_DIR/$4
  log "run: SIGTERM during a paced stream (drain ${DRAIN_TIMEOUT_S} s inside stop timeout ${STOP_TIMEOUT_S} s)"
  podman rm -f "$NAME-paced" >/dev/null 2>&1 || true
  podman run -d --name "$NAME-paced" --no-healthcheck "${OPENBLAS_ENV[@]}" --network=host -v "$RUN_DIR:/work" \
    --entrypoint bailando-client "$IMAGE" --server "127.0.0.1:$port" --features /work/features.npy \
    --pace --out /work/drain_joints.npy --codes-out /work/drain_codes.npy --quiet >/dev/null
  local deadline=$((SECONDS + 30))
  until [ "$(metric "$metrics" bailando_active_streams)" = 1 ]; do
    [ "$SECONDS" -lt "$deadline" ] || fail "the paced stream never became active"
    sleep 0.5
  done
  sleep 2  # inside the stream: it lasts ~CLIP_SECONDS at 7.5 frames/s
  local stop_start=$SECONDS
  no_timer_noise podman stop "$server" >/dev/null &  # the image's STOPSIGNAL, then SIGKILL after --stop-timeout
  local stopper=$!
  sleep 1
  if client --server "127.0.0.1:$port" --health >/dev/null 2>&1; then
    fail "health still SERVING while draining"
  fi
  local probes_url=${metrics%/metrics}
  [ "$(http_code "$probes_url/readyz")" = 503 ] || fail "/readyz not 503 while draining"
  [ "$(http_code "$probes_url/livez")" = 200 ] || fail "/livez not 200 while draining"
  wait "$stopper" || fail "podman stop"
  local stop_s=$((SECONDS - stop_start)) exit_code paced_code
  exit_code=$(podman inspect --format '{{.State.ExitCode}}' "$server")
  paced_code=$(podman wait "$NAME-paced")
  podman logs "$server" >"$RUN_DIR/drained-server.log" 2>&1
  podman logs "$NAME-paced" >"$RUN_DIR/paced-client.log" 2>&1
  grep -E 'SIGTERM|drain' "$RUN_DIR/drained-server.log" >&2 || true
  [ "$exit_code" = 0 ] || fail "server exited $exit_code after SIGTERM (137 = killed at the stop timeout)"
  [ "$stop_s" -lt "$STOP_TIMEOUT_S" ] || fail "stop took $stop_s s, not inside the $STOP_TIMEOUT_S s stop timeout"
  grep -q 'draining: 1 active' "$RUN_DIR/drained-server.log" || fail "SIGTERM did not arrive during the stream"
  grep -q 'drained: every stream finished' "$RUN_DIR/drained-server.log" || fail "the drain did not finish the stream"
  [ "$paced_code" = 0 ] || fail "the stream in flight at SIGTERM failed (client exit $paced_code)"
  compare codes "${ref}_codes.npy" "$RUN_DIR/drain_codes.npy" >&2 || fail "drained stream: codes differ"
  compare close "${ref}_joints.npy" "$RUN_DIR/drain_joints.npy" "$JOINTS_REL_TOL" >&2 \
    || fail "drained stream: joints differ"
  record "SIGTERM 2 s into a paced ${CLIP_SECONDS} s stream: stream complete and equal to offline, health NOT_SERVING" \
    "and /readyz 503 (/livez 200) during the drain, server exit 0 after $stop_s s (stop timeout $STOP_TIMEOUT_S s)"
  no_timer_noise podman rm -f "$server" "$NAME-paced" >/dev/null
}

# --------------------------------------------------------------------------------------------
compose() {
  BAILANDO_IMAGE=$IMAGE BAILANDO_LB_IMAGE=$LB_IMAGE BASE_IMAGE=$BASE_IMAGE BAILANDO_LB_PORT=127.0.0.1:$LB_PORT \
    podman-compose -p "$NAME" -f "$ROOT/docker/compose.yaml" "$@"
}

replica_metric() {  # replica_metric CONTAINER NAME: from inside (the replicas publish no ports)
  # bash's /dev/tcp: the runtime image has no HTTP client, and needs none.
  podman exec "$1" bash -c 'exec 3<>/dev/tcp/127.0.0.1/9090 &&
    printf "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n" >&3 && cat <&3' |
    tr -d '\r' | awk -v n="$2" '$1 == n {print $2}'
}

step_scale() {
  if ! podman image exists "$IMAGE" || ! podman image exists "$LB_IMAGE"; then
    fail "images missing: run the image step"
  fi
  [ -f "$RUN_DIR/features_short.npy" ] || fail "no $RUN_DIR/features_short.npy: run the run step"
  log "scale: docker/compose.yaml with podman-compose (2 replicas behind nginx on port $LB_PORT)"
  compose down >/dev/null 2>&1 || true
  # --no-build: the images were built above with --network=host; podman-compose would not pass it.
  compose up -d --no-build >"$RUN_DIR/compose-up.log" 2>&1 || { cat "$RUN_DIR/compose-up.log" >&2; fail "podman-compose up"; }
  local replicas
  mapfile -t replicas < <(podman ps --filter "label=com.docker.compose.project=$NAME" \
    --filter "label=com.docker.compose.service=bailando" --format '{{.Names}}' | sort)
  [ ${#replicas[@]} -eq 2 ] || fail "expected 2 replicas, found ${#replicas[@]}: ${replicas[*]}"
  local r deadline=$((SECONDS + 300))
  for r in "${replicas[@]}"; do
    until podman exec "$r" bailando-client --server 127.0.0.1:50051 --health >/dev/null 2>&1; do
      [ "$SECONDS" -lt "$deadline" ] || fail "replica $r not SERVING"
      sleep 2
    done
  done
  wait_serving "127.0.0.1:$LB_PORT" 60
  log "scale: both replicas SERVING; 6 concurrent streams through the balancer"
  local pids=() i
  for i in 1 2 3 4 5 6; do
    client --server "127.0.0.1:$LB_PORT" --features /work/features_short.npy --out "/work/lb_$i.npy" \
      --codes-out "/work/lb_codes_$i.npy" --quiet &
    pids+=($!)
  done
  for i in "${pids[@]}"; do wait "$i" || fail "a stream through the balancer failed"; done
  for i in 1 2 3 4 5 6; do
    compare codes "$RUN_DIR/offline_short_codes.npy" "$RUN_DIR/lb_codes_$i.npy" >/dev/null || fail "balanced stream $i: codes differ"
  done
  local counts=() total=0 n
  for r in "${replicas[@]}"; do
    n=$(replica_metric "$r" bailando_streams_started_total)
    n=${n:-0}
    counts+=("$r=$n")
    total=$((total + ${n%.*}))
    [ "${n%.*}" -ge 1 ] || fail "replica $r served no stream (${counts[*]})"
  done
  [ "$total" -eq 6 ] || fail "replicas report $total streams, expected 6 (${counts[*]})"
  podman logs "${NAME}_lb_1" >"$RUN_DIR/lb.log" 2>&1 || true
  record "scale-out: 6 streams through nginx spread as ${counts[*]} (bailando_streams_started_total); upstreams in the nginx log: $(grep -o 'upstream=[0-9.:]*' "$RUN_DIR/lb.log" | sort | uniq -c | tr -s ' ' | tr '\n' ';')"
  compose down >/dev/null 2>&1 || fail "podman-compose down"
}

# --------------------------------------------------------------------------------------------
cleanup() {
  local code=$?
  podman rm -f "$NAME-server" "$NAME-paced" "$NAME-mounted" "$NAME-tls" "$NAME-reload" >/dev/null 2>&1 || true
  if command -v podman-compose >/dev/null && [ -n "$(podman ps -aq --filter "label=com.docker.compose.project=$NAME")" ]; then
    compose down >/dev/null 2>&1 || true
  fi
  podman network rm "${NAME}_default" >/dev/null 2>&1 || true
  if [ "$code" -eq 0 ]; then
    log "PASS in $(($(date +%s) - T0)) s; figures in $SUMMARY"
  else
    log "FAILED (exit $code); logs in $CACHE"
  fi
}

main() {
  [ "$(id -u)" -eq 0 ] || { echo "docker/test.sh: run as root (apt-get, debootstrap, rootful podman)" >&2; exit 1; }
  local steps=("$@")
  [ ${#steps[@]} -gt 0 ] || steps=(setup base image run scale)
  for s in "${steps[@]}"; do
    case "$s" in setup | base | image | run | scale) ;; *) echo "docker/test.sh: unknown step $s" >&2; exit 2 ;; esac
  done
  mkdir -p "$CACHE"
  printf '# docker/test.sh %s, %s, source %s\n' "${steps[*]}" "$(date -u +%FT%TZ)" "$SOURCE" >"$SUMMARY"
  trap cleanup EXIT
  for s in "${steps[@]}"; do "step_$s"; done
  record "docker/test.sh ${steps[*]}: total $(($(date +%s) - T0)) s"
  # Exit from inside main: bash reads a script as it runs it, and a file edited during a run
  # must not be read on after main returns.
  exit 0
}

main "$@"
