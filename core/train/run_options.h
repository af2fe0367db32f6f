// Options every training stage shares: where the run lives, resuming, time-boxing, the storage
// dtype of the final model, and where progress goes; and what a stage reports back.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

#include "core/model/safetensors.h"
#include "core/train/progress.h"

namespace bailando::train {

struct RunOptions {
  std::string out_dir;     // run directory: final model, checkpoint/, train_log.jsonl
  bool resume = false;     // continue from out_dir/checkpoint (an error if it was made differently)
  int64_t iterations = 0;  // > 0 overrides the config's length of the stage (its first phase)
  int64_t stop_after = 0;  // > 0: stop once this many steps are done, with a checkpoint, and
                           // write no final model (time-boxed runs; the resume tests)
  model::TensorDtype storage = model::TensorDtype::kF32;  // dtype of the final model's weights
  std::ostream* log = nullptr;                            // progress lines (nullptr: silent)
};

struct StageResult {
  int64_t steps_done = 0;
  int64_t total_steps = 0;
  bool finished = false;  // ran to total_steps and wrote the final model into out_dir
  Metrics last_metrics;   // averages over the last reporting interval
  double seconds = 0;     // wall time of this invocation
};

// LibTorch's intra-op thread count for training (0 leaves its default: all cores). Declared here so
// that command-line code need not include LibTorch.
void SetTrainingThreads(int threads);

}  // namespace bailando::train
