// Seeded code sampling (see sampling.h).
#include "core/generation/sampling.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/field_error.h"
#include "core/common/seed_mix.h"

namespace bailando {

absl::Status ValidateSampling(const SamplingOptions& options, int64_t codebook_size) {
  if (!(options.temperature >= 0 && options.temperature <= kMaxTemperature)) {
    return InvalidFieldArgument(
        "temperature", absl::StrCat("temperature = ", options.temperature, " is outside [0, ",
                                    kMaxTemperature, "] (0 = greedy)"));
  }
  if (options.top_k < 0 || options.top_k > codebook_size) {
    return InvalidFieldArgument("top_k", absl::StrCat("top_k = ", options.top_k, " is outside [0, ",
                                                      codebook_size, "] (0 = every code)"));
  }
  if (!(options.top_p > 0 && options.top_p <= 1)) {
    return InvalidFieldArgument(
        "top_p", absl::StrCat("top_p = ", options.top_p, " is outside (0, 1] (1 = every code)"));
  }
  if (options.temperature == 0 && (options.top_k != 0 || options.top_p != 1.0)) {
    // The field named is the one that asks for sampling (top_k when both do).
    return InvalidFieldArgument(
        options.top_k != 0 ? "top_k" : "top_p",
        "top_k and top_p need temperature > 0 (temperature 0 is greedy decoding)");
  }
  return absl::OkStatus();
}

double SamplingUniform(uint64_t seed, int64_t step, int half) {
  const uint64_t bits = MixSeed(seed, static_cast<uint64_t>(step), static_cast<uint64_t>(half + 1));
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

int64_t SampleCode(absl::Span<const float> logits, const SamplingOptions& options, double uniform) {
  const int64_t n = static_cast<int64_t>(logits.size());
  const double top = *std::max_element(logits.begin(), logits.end());
  std::vector<double> weight(n);
  for (int64_t i = 0; i < n; ++i) weight[i] = std::exp((logits[i] - top) / options.temperature);
  // Codes by decreasing probability, the lower code first among equals.
  std::vector<int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t b) { return weight[a] > weight[b]; });
  int64_t keep = options.top_k > 0 ? std::min<int64_t>(options.top_k, n) : n;
  double total = 0;
  for (int64_t r = 0; r < keep; ++r) total += weight[order[r]];
  if (options.top_p < 1.0) {
    double mass = 0;
    for (int64_t r = 0; r < keep; ++r) {
      mass += weight[order[r]];
      if (mass >= options.top_p * total) {
        keep = r + 1;
        total = mass;
        break;
      }
    }
  }
  const double target = uniform * total;
  double cumulative = 0;
  for (int64_t r = 0; r < keep; ++r) {
    cumulative += weight[order[r]];
    if (target < cumulative) return order[r];
  }
  return order[keep - 1];  // rounding at the very top of the range
}

}  // namespace bailando
