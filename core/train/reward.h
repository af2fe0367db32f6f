// Bailando's actor-critic reward (models/up_down_half_reward.py, UpDownReward) for decoded windows,
// one value per code step (8 frames):
//  - beat-align reward: music beats (the 60 fps beat column) and motion beats (MotionBeats of the
//    window) are each max-pooled over the step's 8 frames; reward = (music * motion - 0.5) * 10,
//    i.e. +5 for a step where a motion beat meets a music beat, -5 otherwise;
//  - facing consistency (weighted by `rate`, 0 in the original config): per frame the horizontal
//    normals of the upper body (collars 13, 14; signed towards head - neck) and of the lower body
//    (knees 4, 5; signed by the knees' offsets from hips and ankles) are compared; a step scores 1
//    when the dot product is >= 0 in all its frames, else the smallest dot product.
//    (The original signs the lower normal with the upper body's sign, a slip that makes the term
//    depend on the knee plane's arbitrary orientation; here each normal uses its own sign.)
// Poses are what the VQ-VAE decoder outputs, as the original feeds them: model space, joint 0 =
// root velocity, joints 1..23 relative to the root.
#pragma once

#include <torch/torch.h>

namespace bailando::train {

inline constexpr int kRewardFramesPerStep = 8;

// pose (B, 8S, 24, 3) or (B, 8S, 72); beats60 (B, 8S) 0/1 -> (B, S) float32.
torch::Tensor BeatAlignReward(const torch::Tensor& pose, const torch::Tensor& beats60);
// pose as above -> (B, S) in [-1, 0) or exactly 1.
torch::Tensor FacingReward(const torch::Tensor& pose);
// rate * FacingReward + BeatAlignReward (the facing term is skipped when rate is 0).
torch::Tensor DanceReward(const torch::Tensor& pose, const torch::Tensor& beats60, double rate);

}  // namespace bailando::train
