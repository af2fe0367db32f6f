// The beat-align and facing rewards.
#include "core/train/reward.h"

#include <vector>

#include "core/common/constants.h"
#include "core/metrics/motion_beats.h"

namespace bailando::train {
namespace {

torch::Tensor AsJoints(const torch::Tensor& pose) {  // -> (B, T, 24, 3) float32 contiguous
  return pose.detach().to(torch::kFloat).contiguous().view({pose.size(0), pose.size(1), 24, 3});
}

torch::Tensor MaxPoolSteps(const torch::Tensor& per_frame) {  // (B, 8S) -> (B, S)
  const int64_t b = per_frame.size(0), t = per_frame.size(1);
  return std::get<0>(per_frame.view({b, t / kRewardFramesPerStep, kRewardFramesPerStep}).max(2));
}

torch::Tensor Normalised(const torch::Tensor& v) {
  return v / v.norm(2, -1, /*keepdim=*/true).clamp_min(1e-8);
}

torch::Tensor Dot(const torch::Tensor& a, const torch::Tensor& b) { return (a * b).sum(-1); }

}  // namespace

torch::Tensor BeatAlignReward(const torch::Tensor& pose, const torch::Tensor& beats60) {
  torch::NoGradGuard no_grad;
  torch::Tensor joints = AsJoints(pose);
  const int64_t b = joints.size(0), t = joints.size(1);
  TORCH_CHECK(t % kRewardFramesPerStep == 0, "BeatAlignReward: ", t,
              " frames is not a whole number of steps");
  TORCH_CHECK(beats60.size(0) == b && beats60.size(1) == t, "BeatAlignReward: beats ",
              beats60.sizes(), " for pose ", pose.sizes());
  torch::Tensor dance_beats = torch::zeros({b, t});
  auto mark = dance_beats.accessor<float, 2>();
  for (int64_t i = 0; i < b; ++i) {
    for (int64_t f : metrics::MotionBeats(joints[i].data_ptr<float>(), t)) mark[i][f] = 1.0f;
  }
  torch::Tensor music = MaxPoolSteps(beats60.detach().to(torch::kFloat));
  return (music * MaxPoolSteps(dance_beats) - 0.5) * 10.0;
}

torch::Tensor FacingReward(const torch::Tensor& pose) {
  torch::NoGradGuard no_grad;
  torch::Tensor p = AsJoints(pose);
  auto joint = [&](int j) { return p.select(2, j); };  // (B, T, 3)
  torch::Tensor up = Normalised(torch::cross(joint(14), joint(13), -1));
  torch::Tensor up_sign = Dot(up, joint(15) - joint(12));
  up = up * (up_sign / (up_sign.abs() + 1e-5)).unsqueeze(-1);
  torch::Tensor down = Normalised(torch::cross(joint(4), joint(5), -1));
  torch::Tensor down_sign = Dot(down, (joint(4) - joint(1)) + (joint(5) - joint(2)) +
                                          (joint(4) - joint(7)) + (joint(5) - joint(8)));
  down = down * (down_sign / (down_sign.abs() + 1e-5)).unsqueeze(-1);
  torch::Tensor horizontal = torch::tensor({1.0f, 0.0f, 1.0f});       // y is up: drop it
  torch::Tensor agreement = Dot(up * horizontal, down * horizontal);  // (B, T)
  const int64_t b = agreement.size(0), t = agreement.size(1);
  torch::Tensor reward =
      std::get<0>(agreement.view({b, t / kRewardFramesPerStep, kRewardFramesPerStep}).min(2));
  return torch::where(reward >= 0, torch::ones_like(reward), reward);
}

torch::Tensor StepJointSpeed(const torch::Tensor& pose) {
  torch::NoGradGuard no_grad;
  torch::Tensor p = AsJoints(pose);  // (B, T, 24, 3)
  const int64_t b = p.size(0), t = p.size(1);
  TORCH_CHECK(t % kRewardFramesPerStep == 0 && t >= 2, "StepJointSpeed: ", t,
              " frames is not a whole number of steps");
  torch::Tensor root_velocity = p.select(2, 0).narrow(1, 0, t - 1).unsqueeze(2);  // (B, T-1, 1, 3)
  torch::Tensor relative = p.narrow(2, 1, kNumJoints - 1);
  torch::Tensor moved = relative.narrow(1, 1, t - 1) - relative.narrow(1, 0, t - 1) + root_velocity;
  torch::Tensor speed = torch::cat({root_velocity, moved}, 2).norm(2, -1).mean(2);  // (B, T-1)
  speed = torch::cat({speed, speed.narrow(1, t - 2, 1)}, 1);                        // (B, T)
  return speed.view({b, t / kRewardFramesPerStep, kRewardFramesPerStep}).mean(2);
}

torch::Tensor SpeedFloorReward(const torch::Tensor& pose, double floor_m_per_frame) {
  TORCH_CHECK(floor_m_per_frame > 0, "SpeedFloorReward: floor must be > 0");
  return -(1.0 - StepJointSpeed(pose) / floor_m_per_frame).clamp_min(0.0);
}

torch::Tensor DanceReward(const torch::Tensor& pose, const torch::Tensor& beats60,
                          const RewardWeights& weights) {
  torch::Tensor reward = BeatAlignReward(pose, beats60);
  if (weights.facing != 0.0) reward = reward + weights.facing * FacingReward(pose);
  if (weights.speed != 0.0) {
    reward = reward + weights.speed * SpeedFloorReward(pose, weights.speed_floor_m_per_frame);
  }
  return reward;
}

}  // namespace bailando::train
