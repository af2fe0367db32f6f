// Seed mixing, the one implementation: the SplitMix64 output function (Steele, Lea and Flood;
// prng.di.unimi.it) and the mix of a seed with two counters that the sampler (a draw per seed,
// step and body half), the trainers (a seed per stage and step) and the evaluator use. Changing
// it changes every seeded result, so it is written once.
#pragma once

#include <cstdint>

namespace bailando {

// SplitMix64's output for the state `x` (the stream's next state is x + 0x9E3779B97F4A7C15).
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A seed mixed with two counters: SplitMix64(SplitMix64(SplitMix64(seed) ^ a) ^ b).
inline uint64_t MixSeed(uint64_t seed, uint64_t a, uint64_t b = 0) {
  return SplitMix64(SplitMix64(SplitMix64(seed) ^ a) ^ b);
}

}  // namespace bailando
