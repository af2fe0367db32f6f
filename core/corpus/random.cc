// xoshiro256** and SplitMix64, written from the published algorithm descriptions
// (prng.di.unimi.it).
#include "core/corpus/random.h"

#include <cmath>

#include "core/common/seed_mix.h"

namespace bailando::corpus {
namespace {

// The SplitMix64 stream: the output for `state`, then the state advances.
uint64_t NextSplitMix64(uint64_t& state) {
  const uint64_t out = SplitMix64(state);
  state += 0x9E3779B97F4A7C15ull;
  return out;
}

uint64_t RotateLeft(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

uint64_t DeriveSeed(uint64_t seed, std::initializer_list<uint64_t> tags) {
  uint64_t state = seed;
  uint64_t mixed = NextSplitMix64(state);
  for (uint64_t tag : tags) {
    state ^= tag + 0x632BE59BD9B4E019ull + (mixed << 6) + (mixed >> 2);
    mixed = NextSplitMix64(state);
  }
  return mixed;
}

Random::Random(uint64_t seed) {
  uint64_t s = seed;
  for (uint64_t& word : state_) word = NextSplitMix64(s);
}

uint64_t Random::NextU64() {
  const uint64_t result = RotateLeft(state_[1] * 5, 7) * 9;
  const uint64_t t = state_[1] << 17;
  state_[2] ^= state_[0];
  state_[3] ^= state_[1];
  state_[1] ^= state_[2];
  state_[0] ^= state_[3];
  state_[2] ^= t;
  state_[3] = RotateLeft(state_[3], 45);
  return result;
}

double Random::Uniform01() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }

double Random::Uniform(double low, double high) { return low + (high - low) * Uniform01(); }

int Random::UniformInt(int low, int high) {
  const uint64_t span = static_cast<uint64_t>(static_cast<int64_t>(high) - low) + 1;
  // Rejection keeps the draw exactly uniform; the loop runs more than once with probability <
  // 2^-32.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % span;
  uint64_t draw;
  do {
    draw = NextU64();
  } while (draw >= limit);
  return static_cast<int>(low + static_cast<int64_t>(draw % span));
}

bool Random::Bernoulli(double probability) { return Uniform01() < probability; }

double Random::Normal(double mean, double stddev) {
  const double u1 = 1.0 - Uniform01();  // (0, 1]: log is finite
  const double u2 = Uniform01();
  return mean + stddev * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

int Random::WeightedIndex(const std::vector<double>& weights) {
  double total = 0;
  for (double w : weights) total += w;
  double target = Uniform01() * total;
  for (size_t i = 0; i < weights.size(); ++i) {
    if (target < weights[i]) return static_cast<int>(i);
    target -= weights[i];
  }
  // Rounding can leave target a hair above the last positive weight.
  for (size_t i = weights.size(); i-- > 0;) {
    if (weights[i] > 0) return static_cast<int>(i);
  }
  return 0;
}

}  // namespace bailando::corpus
