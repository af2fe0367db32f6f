// Rollouts of the GPT policy for many clips at once, as the original's sample() with the default
// sliding window (shift None): step k conditions on music m[1..k+1] and the codes so far, both cut
// to the last block_size - 1 steps, and appends the argmax code of each half (temperature 0, the
// original and serving) or a code drawn from softmax(logits / temperature) (exploration for the
// actor-critic stage; draws from LibTorch's default generator: seed it first). N music frames give
// N codes (the start codes and N - 1 steps), as in serving (core/generation).
#pragma once

#include <cstdint>
#include <vector>

#include "core/model/gpt.h"
#include "core/train/clip_codes.h"

namespace bailando::train {

struct RolloutRequest {
  const float* music = nullptr;  // (num_frames, n_music)
  int64_t num_frames = 0;        // N >= 1
  int64_t start_up = 0, start_down = 0;
};

// Runs every request (those alive at a step share one batched full-window forward, at most
// max_batch windows each). The GPT is switched to eval mode; no gradients.
std::vector<ClipCodes> GreedyRollouts(model::CrossCondGPT2Impl& gpt,
                                      const std::vector<RolloutRequest>& requests,
                                      int64_t max_batch = 64, double temperature = 0.0);

}  // namespace bailando::train
