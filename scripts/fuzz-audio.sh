#!/usr/bin/env bash
# Builds the music front end's libFuzzer target with clang (ASan + UBSan, only core/common and
# core/audio: no LibTorch) and fuzzes ExtractFeaturesFromBytes / ExtractFeatures.
#   scripts/fuzz-audio.sh [SECONDS]       default 25 s; ctest's audio_fuzz_smoke runs 20 s
#   scripts/fuzz-audio.sh 3600            a long run (FUZZ_JOBS=2 to use both cores)
# FUZZ_BUILD_DIR (default build-fuzz) holds the build, the generated seeds, the growing corpus and
# artifacts/; any crash, leak, sanitizer report or timeout there fails the run (exit code != 0).
# FUZZ_FRESH_CORPUS=1 starts from the seeds alone (the ctest smoke run: a grown corpus would make
# its start-up pass longer every time).
set -euo pipefail
cd "$(dirname "$0")/.."
RUN_SECONDS=${1:-25}
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${FUZZ_JOBS:-1}
if ! command -v clang++ >/dev/null; then
  echo "fuzz-audio: clang++ not found (scripts/install-deps.sh installs it)" >&2
  exit 1
fi
if [ ! -f "$BUILD/build.ninja" ]; then
  cmake -S fuzz -B "$BUILD" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
fi
cmake --build "$BUILD" --target audio_features_fuzzer audio_fuzz_seed_corpus -j"$(nproc)" | grep -v '^\[' || true
test -x "$BUILD/audio_features_fuzzer" || { echo "fuzz-audio: build failed" >&2; exit 1; }
if [ "${FUZZ_FRESH_CORPUS:-0}" = 1 ]; then rm -rf "$BUILD/corpus"; fi
mkdir -p "$BUILD/seeds" "$BUILD/corpus" "$BUILD/artifacts"
"$BUILD/audio_fuzz_seed_corpus" "$BUILD/seeds"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
args=(-max_total_time="$RUN_SECONDS" -max_len=65536 -timeout=30 -rss_limit_mb=4096
      -artifact_prefix="$BUILD/artifacts/" -print_final_stats=1)
if [ "$JOBS" -gt 1 ]; then args+=(-jobs="$JOBS" -workers="$JOBS"); fi
exec "$BUILD/audio_features_fuzzer" "${args[@]}" "$BUILD/corpus" "$BUILD/seeds"
