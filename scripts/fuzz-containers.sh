#!/usr/bin/env bash
# Builds the container fuzzers with clang (ASan + UBSan; core/common and the safetensors reader,
# no LibTorch) and fuzzes each for SECONDS: npy_fuzzer (ParseNpy and the conversions) and
# safetensors_fuzzer (SafetensorsFile::FromBytes and every validated byte range).
#   scripts/fuzz-containers.sh [SECONDS]   default 20 s each; ctest's container_fuzz_smoke runs 15 s
# FUZZ_BUILD_DIR (default build-fuzz) is shared with scripts/fuzz-audio.sh; corpora grow in
# corpus-npy/ and corpus-safetensors/, findings go to artifacts/. Any crash, leak, sanitizer
# report or timeout fails the run. FUZZ_FRESH_CORPUS=1 starts from the seeds alone.
set -euo pipefail
cd "$(dirname "$0")/.."
RUN_SECONDS=${1:-20}
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
if ! command -v clang++ >/dev/null; then
  echo "fuzz-containers: clang++ not found (scripts/install-deps.sh installs it)" >&2
  exit 1
fi
if [ ! -f "$BUILD/build.ninja" ]; then
  cmake -S fuzz -B "$BUILD" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
fi
cmake --build "$BUILD" --target npy_fuzzer safetensors_fuzzer container_seed_corpus \
  -j"$(nproc)" | grep -v '^\[' || true
for f in npy safetensors; do
  test -x "$BUILD/${f}_fuzzer" || { echo "fuzz-containers: build failed" >&2; exit 1; }
  if [ "${FUZZ_FRESH_CORPUS:-0}" = 1 ]; then rm -rf "$BUILD/corpus-$f"; fi
  mkdir -p "$BUILD/seeds-$f" "$BUILD/corpus-$f" "$BUILD/artifacts"
done
"$BUILD/container_seed_corpus" "$BUILD/seeds-npy" "$BUILD/seeds-safetensors"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
for f in npy safetensors; do
  echo "fuzz-containers: ${f}_fuzzer for $RUN_SECONDS s" >&2
  "$BUILD/${f}_fuzzer" -max_total_time="$RUN_SECONDS" -max_len=16384 -timeout=10 \
    -rss_limit_mb=2048 -artifact_prefix="$BUILD/artifacts/$f-" -print_final_stats=1 \
    "$BUILD/corpus-$f" "$BUILD/seeds-$f"
done
