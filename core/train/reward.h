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
//  - speed floor (an addition, weight 0 = off): a penalty for steps slower than a floor, against
//    the beat reward's degenerate optimum (docs/training.md).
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
// pose as above -> (B, S): the mean world joint speed of each step's 8 frames, metres per frame.
// World speed from model space: joint 0 moves by the root velocity v[f], joint j >= 1 by
// v[f] + (p_j[f+1] - p_j[f]); the window's last frame repeats the previous frame's speed.
torch::Tensor StepJointSpeed(const torch::Tensor& pose);
// pose as above -> (B, S) in [-1, 0]: -max(0, 1 - StepJointSpeed / floor), floor in metres per
// frame (> 0): 0 at or above the floor, -1 for a statue.
torch::Tensor SpeedFloorReward(const torch::Tensor& pose, double floor_m_per_frame);

struct RewardWeights {
  double facing = 0;  // the original's reward_rate
  double speed = 0;   // weight of SpeedFloorReward (0 = off, the original)
  double speed_floor_m_per_frame = 0;
};
// BeatAlignReward + facing * FacingReward + speed * SpeedFloorReward (terms of weight 0 skipped).
torch::Tensor DanceReward(const torch::Tensor& pose, const torch::Tensor& beats60,
                          const RewardWeights& weights);

}  // namespace bailando::train
