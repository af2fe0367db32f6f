// Choosing a code from the GPT's logits: greedy (the reference's behaviour) or seeded sampling
// with temperature, top-k and nucleus (top-p) filtering. A draw depends only on the stream's seed,
// the step and the body half (a counter-based generator), and the logits, which the step engine
// makes independent of batch mates: so a stream's dance depends only on (model, music, options,
// seed), not on what it is batched with, the thread count, streaming or latency mode.
#pragma once

#include <cstdint>

#include "absl/status/status.h"
#include "absl/types/span.h"

namespace bailando {

struct SamplingOptions {
  // 0 = greedy: the most probable code (exactly the reference sampler). > 0: codes are drawn from
  // softmax(logits / temperature); at most kMaxTemperature.
  double temperature = 0;
  int top_k = 0;       // with temperature > 0: only the k most probable codes (0 = all)
  double top_p = 1.0;  // with temperature > 0: the smallest set holding this probability (1 = all)
  uint64_t seed = 0;   // with temperature > 0: the stream's random seed
};

inline constexpr double kMaxTemperature = 10.0;

// INVALID_ARGUMENT naming the option in its message and, structurally, in its field payload
// (core/common/field_error.h: "temperature", "top_k", "top_p"): temperature in [0, 10], top_k in
// [0, codebook_size], top_p in (0, 1]; top_k and top_p need temperature > 0.
absl::Status ValidateSampling(const SamplingOptions& options, int64_t codebook_size);

// The uniform number in [0, 1) of step `step` (0-based) and body half `half` (0 up, 1 down) of a
// stream with this seed (SplitMix64 of the three; 53 random bits).
double SamplingUniform(uint64_t seed, int64_t step, int half);

// A code drawn from one row of logits (V floats) with temperature > 0, using `uniform` in [0, 1).
// Probabilities are computed in double; ties in the top-k / top-p order go to the lower code.
int64_t SampleCode(absl::Span<const float> logits, const SamplingOptions& options, double uniform);

}  // namespace bailando
