// Deterministic pseudo-random numbers for the corpus generator: the same seed gives the same
// numbers on every platform and standard library (std:: distributions are implementation-defined).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <vector>

namespace bailando::corpus {

// Mixes a seed with a list of integer tags (SplitMix64 finaliser), e.g. DeriveSeed(corpus, {split,
// i}), so that independent streams (per clip, per instrument) never share state.
uint64_t DeriveSeed(uint64_t seed, std::initializer_list<uint64_t> tags);

// xoshiro256** (Blackman and Vigna), seeded through SplitMix64.
class Random {
 public:
  explicit Random(uint64_t seed);

  uint64_t NextU64();
  double Uniform01();                       // [0, 1), 53 random bits
  double Uniform(double low, double high);  // [low, high)
  int UniformInt(int low, int high);        // inclusive on both ends; low <= high
  bool Bernoulli(double probability);
  double Normal(double mean, double stddev);  // Box-Muller, no cached second value
  // Index drawn with probability proportional to weights[i] (weights >= 0, not all zero).
  int WeightedIndex(const std::vector<double>& weights);

 private:
  uint64_t state_[4];
};

}  // namespace bailando::corpus
