#!/usr/bin/env bash
# The model-core speed table (README, Performance) in one command: the original Bailando code
# (bench/model/original_baseline.py, Debian's python3-torch) and then model_bench at each
# precision, back to back on the same full-size weights, and the speed-ups per thread count
# (bench/model/speedup_table.py). Takes about 10 minutes on 2 cores. Run it on a quiet machine:
# only the ratios of one run mean much on a shared VM.
#
# Usage: scripts/bench-vs-original.sh CHECKOUT_OF_lisiyao21/Bailando [PRECISIONS] [OUT_DIR]
#   PRECISIONS: comma-separated, default fp32,bf16,int8 (bf16 needs AVX512-BF16)
#   BUILD_DIR (default build), BAILANDO_BENCH_MODEL (default <build>/bench-data/cc_motion_gpt-seed1,
#   created by init-model on first use).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 1 ]; then
  sed -n '2,12p' "$0" >&2
  exit 2
fi
SOURCE=$1
PRECISIONS=${2:-fp32,bf16,int8}
OUT=${3:-$(mktemp -d)}
BUILD_DIR=${BUILD_DIR:-build}
MODEL=${BAILANDO_BENCH_MODEL:-$BUILD_DIR/bench-data/cc_motion_gpt-seed1}
mkdir -p "$OUT"
if [ ! -f "$MODEL/weights.safetensors" ]; then
  "$BUILD_DIR/bin/bailando" init-model --config configs/cc_motion_gpt.json --seed 1 --out "$MODEL"
fi
echo "bench-vs-original: original code, 1 and 2 threads" >&2
/usr/bin/python3 bench/model/original_baseline.py --bailando-src "$SOURCE" --model "$MODEL" \
  --threads 1,2 > "$OUT/original.jsonl"
for precision in ${PRECISIONS//,/ }; do
  echo "bench-vs-original: model_bench --precision=$precision" >&2
  BAILANDO_BENCH_MODEL=$MODEL "$BUILD_DIR/bin/model_bench" --precision="$precision" \
    --benchmark_filter='GptStep(DefaultWindow|Shift15Cycle)|VqvaeDecode|BatchedStep/threads:./B:(1|8)/' \
    --benchmark_format=json > "$OUT/$precision.json"
done
/usr/bin/python3 bench/model/speedup_table.py "$OUT" ${PRECISIONS//,/ }
echo "bench-vs-original: raw figures in $OUT" >&2
