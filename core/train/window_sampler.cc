// Seed mixing and the epoch permutations.
#include "core/train/window_sampler.h"

#include <algorithm>
#include <numeric>
#include <random>

namespace bailando::train {

WindowSampler::WindowSampler(int64_t num_windows, int64_t batch_size, uint64_t seed)
    : num_windows_(num_windows),
      batch_size_(batch_size),
      steps_per_epoch_(std::max<int64_t>(1, num_windows / std::max<int64_t>(1, batch_size))),
      seed_(seed) {}

const std::vector<int64_t>& WindowSampler::Permutation(int64_t epoch) {
  if (epoch != cached_epoch_) {
    cached_.resize(num_windows_);
    std::iota(cached_.begin(), cached_.end(), 0);
    // Fisher-Yates with our own index draw (std::uniform_int_distribution is not portable).
    std::mt19937_64 rng(MixSeed(seed_, 0x5A3D, static_cast<uint64_t>(epoch)));
    for (int64_t i = num_windows_ - 1; i > 0; --i) {
      const uint64_t j = rng() % static_cast<uint64_t>(i + 1);
      std::swap(cached_[i], cached_[j]);
    }
    cached_epoch_ = epoch;
  }
  return cached_;
}

std::vector<int64_t> WindowSampler::BatchOfEpoch(int64_t epoch, int64_t index) {
  const int64_t first = index * batch_size_;
  const std::vector<int64_t>& order = Permutation(epoch);
  std::vector<int64_t> out(batch_size_);
  for (int64_t i = 0; i < batch_size_; ++i) out[i] = order[(first + i) % num_windows_];
  return out;
}

}  // namespace bailando::train
