#!/usr/bin/env bash
# Builds the service and client with a sanitizer and runs their tests:
#   scripts/sanitize.sh address,undefined     build-asan/  (ASan + UBSan)
#   scripts/sanitize.sh thread                build-tsan/  (TSan)
# The serving layer is instrumented; LibTorch, gRPC and the system libraries are not (Debian's
# builds), so TSan sees only our side of their threads. Reports fail the run (halt_on_error).
# SANITIZE_BUILD_DIR overrides the directory.
set -euo pipefail
cd "$(dirname "$0")/.."
SANITIZERS=${1:?usage: scripts/sanitize.sh address,undefined|thread}
case "$SANITIZERS" in
  thread) DIR=${SANITIZE_BUILD_DIR:-build-tsan} ;;
  *) DIR=${SANITIZE_BUILD_DIR:-build-asan} ;;
esac
if [ ! -f "$DIR/build.ninja" ]; then
  cmake -S . -B "$DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DBAILANDO_SANITIZE="$SANITIZERS" >/dev/null
fi
# The tests that carry the label `sanitize` in such a build (tests/CMakeLists.txt).
TARGETS=(service_grpc_test service_scheduler_test service_admission_test service_metrics_test
         service_stream_options_test service_config_test service_http_gateway_test client_cli_test
         request_stream_fuzz)
cmake --build "$DIR" -j"$(nproc)" --target "${TARGETS[@]}" > "$DIR/build.log" 2>&1 ||
  { tail -30 "$DIR/build.log" >&2; echo "sanitize: build failed ($DIR/build.log)" >&2; exit 1; }
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tests/sanitizers/tsan.supp}
ctest --test-dir "$DIR" -L sanitize --output-on-failure -j"$(nproc)"
