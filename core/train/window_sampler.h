// Deterministic, resumable mini-batches of training windows: epoch e visits every window once in a
// permutation drawn from (seed, e), and step s takes the next batch_size windows of that order. A
// step's batch is a pure function of (seed, step), so a resumed run sees the same batches.
#pragma once

#include <cstdint>
#include <vector>

#include "core/common/seed_mix.h"

namespace bailando::train {

// MixSeed (core/common/seed_mix.h) seeds the epochs' permutations and LibTorch per step.

class WindowSampler {
 public:
  WindowSampler(int64_t num_windows, int64_t batch_size, uint64_t seed);

  // floor(num_windows / batch_size), at least 1 (a short epoch wraps around the permutation).
  int64_t steps_per_epoch() const { return steps_per_epoch_; }
  int64_t num_windows() const { return num_windows_; }
  // Window indices of step `step` (0-based), batch_size of them.
  std::vector<int64_t> Batch(int64_t step) {
    return BatchOfEpoch(step / steps_per_epoch_, step % steps_per_epoch_);
  }
  // The index-th batch of epoch `epoch` (for epochs shorter than a full pass).
  std::vector<int64_t> BatchOfEpoch(int64_t epoch, int64_t index);

 private:
  const std::vector<int64_t>& Permutation(int64_t epoch);

  int64_t num_windows_, batch_size_, steps_per_epoch_;
  uint64_t seed_;
  int64_t cached_epoch_ = -1;
  std::vector<int64_t> cached_;
};

}  // namespace bailando::train
