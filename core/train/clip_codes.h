// A clip through the choreographic memory: whole-clip encoding to codes (what the GPT trains on and
// where rollouts start) and decoding codes back to model-space poses.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "core/model/vqvae.h"
#include "core/train/dance_clip.h"

namespace bailando::train {

struct ClipCodes {
  std::vector<int64_t> up, down;  // (N) each: one code per 8 frames
};

// Encodes the clip's model-space pose (root channels zeroed as the original does) -> N codes.
ClipCodes EncodeClip(model::SepVQVAERImpl& vqvae, const DanceClip& clip);

// codes (B, t) per half -> (B, 8t, 72) model-space poses. No gradients.
torch::Tensor DecodeCodes(model::SepVQVAERImpl& vqvae, const torch::Tensor& up,
                          const torch::Tensor& down);

}  // namespace bailando::train
