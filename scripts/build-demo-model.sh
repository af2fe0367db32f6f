#!/usr/bin/env bash
# Rebuilds the shipped demo model (models/demo) from nothing, with the paper's three training stages
# and a choice made on validation clips, never on the test clips:
#   synthetic corpus (train / validation / held-out test) -> train-vqvae -> train-gpt ->
#   finetune-ac (the policy after every epoch) -> evaluate on the validation clips and choose
#   (the GPT or one actor-critic epoch, docs/training.md "Selection") -> F16 export ->
#   the evaluation table on the held-out clips (models/demo/evaluation.json).
# Every step is seeded; the run directory keeps each stage's model, checkpoint and train_log.jsonl.
#
# Usage: scripts/build-demo-model.sh [RUN_DIR]      (default: runs/demo)
# Environment: BUILD_DIR (default build), CONFIG (default configs/demo.json), CLIPS (training
#   clips, default 200), VALIDATION (default 100), HELDOUT (default 100), CORPUS_SEED (default 1),
#   THREADS (default: all cores), AC_THREADS (the actor-critic stage, default 1: its outcome is
#   sensitive to the last bits; results repeat exactly for the same thread counts), SEEDS (runs of
#   the seeded rows of the table, default 3), MODEL_OUT (default models/demo), RESUME=1 (continue
#   interrupted stages).
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=${1:-runs/demo}
BUILD_DIR=${BUILD_DIR:-build}
CONFIG=${CONFIG:-configs/demo.json}
CLIPS=${CLIPS:-200}
VALIDATION=${VALIDATION:-100}
HELDOUT=${HELDOUT:-100}
CORPUS_SEED=${CORPUS_SEED:-1}
THREADS=${THREADS:-0}
AC_THREADS=${AC_THREADS:-1}
SEEDS=${SEEDS:-3}
MODEL_OUT=${MODEL_OUT:-models/demo}
BAILANDO=$BUILD_DIR/bin/bailando
RESUME_FLAG=()
[ "${RESUME:-0}" = 1 ] && RESUME_FLAG=(--resume)

if [ ! -x "$BAILANDO" ]; then
  echo "build-demo-model: building ($BAILANDO is missing)" >&2
  BUILD_DIR=$BUILD_DIR scripts/build.sh
fi
mkdir -p "$RUN"
TIMES="$RUN/timings.txt"
: > "$TIMES"
TOTAL_START=$(date +%s)
stage() {  # stage NAME command...: runs it, logs to RUN/NAME.log (and the terminal), records the time
  local name=$1
  shift
  local start
  start=$(date +%s)
  echo "== $name: $*" >&2
  set +e
  "$@" 2>&1 | tee "$RUN/$name.log" >&2
  local rc=${PIPESTATUS[0]}
  set -e
  [ "$rc" -eq 0 ] || { echo "build-demo-model: $name failed (exit $rc), see $RUN/$name.log" >&2; exit "$rc"; }
  local seconds=$(( $(date +%s) - start ))
  printf '%-12s %6d s\n' "$name" "$seconds" | tee -a "$TIMES" >&2
}

CORPUS="$RUN/corpus"
if [ -f "$CORPUS/index.json" ] && [ "${RESUME:-0}" = 1 ]; then
  echo "== corpus: reusing $CORPUS" >&2
else
  stage corpus "$BAILANDO" synth-corpus --clips "$CLIPS" --validation "$VALIDATION" \
    --heldout "$HELDOUT" --seed "$CORPUS_SEED" --force --out "$CORPUS"
fi
stage vqvae "$BAILANDO" train-vqvae --config "$CONFIG" --data "$CORPUS" --out "$RUN/vqvae" \
  --threads "$THREADS" "${RESUME_FLAG[@]}"
stage gpt "$BAILANDO" train-gpt --config "$CONFIG" --vqvae "$RUN/vqvae" --data "$CORPUS" \
  --out "$RUN/gpt" --threads "$THREADS" "${RESUME_FLAG[@]}"
stage ac "$BAILANDO" finetune-ac --config "$CONFIG" --model "$RUN/gpt" --data "$CORPUS" \
  --out "$RUN/ac" --threads "$AC_THREADS" "${RESUME_FLAG[@]}"

# The candidates: the GPT (the baseline of the rule) and the policy after every actor-critic epoch
# (configs/demo.json sets epoch_snapshots). Chosen on the validation clips, greedy, as served.
CANDIDATES=(--model "GPT (before actor-critic)=$RUN/gpt")
for epoch in "$RUN"/ac/epochs/epoch_*; do
  [ -d "$epoch" ] && CANDIDATES+=(--model "actor-critic $(basename "$epoch")=$epoch")
done
stage select "$BAILANDO" evaluate --data "$CORPUS" --split validation --vqvae "$RUN/gpt" \
  "${CANDIDATES[@]}" --seeds 1 --choose "$RUN/chosen.txt" --json "$RUN/selection.json" \
  --threads "$THREADS"
CHOSEN=$(cat "$RUN/chosen.txt")

# The shipped F16 model, and the GPT and the final actor-critic policy in the same storage so that
# every row of the table sees the same rounding.
stage export "$BAILANDO" export-model --model "$CHOSEN" --out "$RUN/export" --storage f16 \
  --name bailando-demo
stage export-gpt "$BAILANDO" export-model --model "$RUN/gpt" --out "$RUN/export-gpt" \
  --storage f16 --name bailando-demo-gpt
stage export-ac "$BAILANDO" export-model --model "$RUN/ac" --out "$RUN/export-ac" --storage f16 \
  --name bailando-demo-actor-critic
# The table on the held-out test clips: ground truth, reconstruction, random codes, the GPT, the
# final actor-critic policy, the shipped model, and two sampling presets of the shipped model.
stage evaluate "$BAILANDO" evaluate --data "$CORPUS" --split heldout --vqvae "$RUN/export" \
  --gpt "$RUN/export-gpt" --ac "$RUN/export-ac" --model "shipped: $(basename "$CHOSEN")=$RUN/export" \
  --sampled "shipped, temperature 1, top-p 0.9=$RUN/export,1,0,0.9" \
  --sampled "shipped, temperature 1.5, top-k 8=$RUN/export,1.5,8,1" \
  --seeds "$SEEDS" --json "$RUN/evaluation.json" --threads "$THREADS"

TOTAL=$(( $(date +%s) - TOTAL_START ))
printf '%-12s %6d s\n' total "$TOTAL" | tee -a "$TIMES" >&2
mkdir -p "$MODEL_OUT"
cp "$RUN/export/config.json" "$RUN/export/weights.safetensors" "$MODEL_OUT/"
cp "$RUN/evaluation.json" "$MODEL_OUT/evaluation.json"
cp "$RUN/selection.json" "$MODEL_OUT/selection.json"
cp "$TIMES" "$MODEL_OUT/build-timings.txt"
echo "build-demo-model: $MODEL_OUT rebuilt in $TOTAL s ($(du -sh "$MODEL_OUT" | cut -f1)) from $CHOSEN; evaluation:" >&2
cat "$RUN/evaluate.log" >&2
