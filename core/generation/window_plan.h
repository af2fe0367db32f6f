// The reference sampler's GPT window for generation step k (models/cross_cond_gpt2.py sample()):
// with L = block_size - 1, steps k < L see codes [0, k]; later steps see the last
// s + (k - L - 1) mod (L - s + 1) codes, s = shift (L when shift is 0, i.e. None). Step k's window
// of `context` codes starting at `start` is conditioned on music frames start + 1 .. start +
// context (docs/bailando-model.md, "Generation").
#pragma once

#include <algorithm>
#include <cstdint>

namespace bailando {

struct Window {
  int64_t start;    // first code of the window
  int64_t context;  // codes in the window, 1 <= context <= block_size - 1
};

inline Window PlanWindow(int64_t step, int64_t block_size, int shift) {
  const int64_t span = block_size - 1;
  if (step < span) return {0, step + 1};
  const int64_t s = shift == 0 ? span : std::min<int64_t>(shift, span);
  const int64_t period = span - s + 1;
  int64_t phase = (step - span - 1) % period;
  if (phase < 0) phase += period;
  const int64_t context = s + phase;
  return {step + 1 - context, context};
}

}  // namespace bailando
