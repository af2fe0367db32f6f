// The actor-critic reward on constructed motions: accents (speed minima) on the music beats score
// higher than the same accents off the beats; the facing term tells matching from opposed halves.
#include "core/train/reward.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/metrics/motion_beats.h"
#include "core/train/dance_clip.h"

namespace bailando::train {
namespace {

// (frames, 24, 3): every joint moves along x with speed zero at frames phase, phase + period, ...
torch::Tensor AccentedMotion(int64_t frames, int64_t period, int64_t phase) {
  torch::Tensor pose = torch::zeros({frames, 24, 3});
  double x = 0;
  for (int64_t f = 0; f < frames; ++f) {
    pose[f].select(1, 0).fill_(x);
    x += 0.02 *
         (1.0 - std::cos(2 * M_PI * static_cast<double>(f - phase) / static_cast<double>(period)));
  }
  return pose;
}

TEST(BeatAlignReward, AccentsOnTheBeatsScoreHigherThanOffThem) {
  const int64_t steps = 16, frames = 8 * steps;
  torch::Tensor beats = torch::zeros({2, frames});
  for (int64_t f = 20; f < frames; f += 32)
    beats.select(1, f).fill_(1.0);  // frames 20, 52, 84, 116
  torch::Tensor pose =
      torch::stack({AccentedMotion(frames, 32, 20), AccentedMotion(frames, 32, 36)});
  torch::Tensor reward = BeatAlignReward(pose, beats);
  ASSERT_EQ(reward.sizes(), torch::IntArrayRef({2, steps}));
  // On the beats: +5 in the steps holding a beat (2, 6, 10, 14), -5 in every other step.
  for (int64_t s = 0; s < steps; ++s) {
    EXPECT_FLOAT_EQ(reward[0][s].item<float>(), s % 4 == 2 ? 5.0f : -5.0f) << "step " << s;
  }
  // Off the beats (minima at 4, 36, 68, 100): no step has both, so every step is -5.
  EXPECT_TRUE(torch::all(reward[1] == -5.0f).item<bool>());
  EXPECT_GT(reward[0].mean().item<double>(), reward[1].mean().item<double>());
}

TEST(BeatAlignReward, AcceptsFlatPosesAndChecksShapes) {
  torch::Tensor pose = torch::zeros({1, 16, 72});
  torch::Tensor beats = torch::ones({1, 16});
  EXPECT_TRUE(torch::all(BeatAlignReward(pose, beats) == -5.0f)
                  .item<bool>());  // a statue has no motion beat
  EXPECT_THROW(BeatAlignReward(torch::zeros({1, 12, 72}), torch::zeros({1, 12})), c10::Error);
  EXPECT_THROW(BeatAlignReward(pose, torch::zeros({1, 8})), c10::Error);
}

// Model-space joints (relative to the root) of a dancer whose lower body faces +z and whose upper
// body faces +z (facing = 1) or -z (facing = -1).
torch::Tensor Stance(double facing) {
  torch::Tensor p = torch::zeros({24, 3});
  auto set = [&](int j, double x, double y, double z) {
    p[j] = torch::tensor({float(x), float(y), float(z)});
  };
  set(1, 0.1, -0.05, 0);  // hips
  set(2, -0.1, -0.05, 0);
  set(4, 0.1, -0.45, 0.05);  // knees slightly forward
  set(5, -0.1, -0.45, 0.05);
  set(7, 0.1, -0.85, 0);  // ankles
  set(8, -0.1, -0.85, 0);
  set(12, 0, 0.45, 0);            // neck
  set(13, 0.1 * facing, 0.4, 0);  // collars
  set(14, -0.1 * facing, 0.4, 0);
  set(15, 0, 0.6, 0.05 * facing);  // head slightly forward
  return p;
}

TEST(FacingReward, MatchingHalvesScoreOneOpposedHalvesNegative) {
  torch::Tensor same = Stance(1.0).unsqueeze(0).repeat({8, 1, 1});
  torch::Tensor opposed = Stance(-1.0).unsqueeze(0).repeat({8, 1, 1});
  torch::Tensor mixed = torch::cat({same.narrow(0, 0, 4), opposed.narrow(0, 0, 4)});
  torch::Tensor reward = FacingReward(torch::stack({same, opposed, mixed}));
  ASSERT_EQ(reward.sizes(), torch::IntArrayRef({3, 1}));
  EXPECT_FLOAT_EQ(reward[0][0].item<float>(), 1.0f);
  EXPECT_LT(reward[1][0].item<float>(), -0.95f);  // min over the step's frames
  EXPECT_FLOAT_EQ(reward[2][0].item<float>(), reward[1][0].item<float>());
}

TEST(DanceReward, RateWeightsTheFacingTerm) {
  torch::Tensor pose = Stance(-1.0).unsqueeze(0).repeat({8, 1, 1}).unsqueeze(0);
  torch::Tensor beats = torch::zeros({1, 8});
  const float facing = FacingReward(pose)[0][0].item<float>();
  EXPECT_FLOAT_EQ(DanceReward(pose, beats, {})[0][0].item<float>(), -5.0f);
  EXPECT_FLOAT_EQ(DanceReward(pose, beats, {.facing = 2.0})[0][0].item<float>(),
                  -5.0f + 2.0f * facing);
}

TEST(StepJointSpeed, EqualsTheWorldJointSpeedOfTheDecodedPose) {
  torch::manual_seed(3);
  const int64_t frames = 24;
  torch::Tensor pose = 0.01 * torch::randn({frames, 72});  // model space: root velocity + offsets
  const float origin[3] = {0, 0, 0};
  const std::vector<float> world = ModelSpaceToWorldJoints(
      absl::Span<const float>(pose.data_ptr<float>(), frames * 72), frames, origin);
  const std::vector<double> per_frame = metrics::MeanJointSpeed(world.data(), frames);  // T - 1
  torch::Tensor steps = StepJointSpeed(pose.unsqueeze(0));
  ASSERT_EQ(steps.sizes(), torch::IntArrayRef({1, 3}));
  for (int s = 0; s < 3; ++s) {
    double sum = 0;
    for (int f = 8 * s; f < 8 * s + 8; ++f) sum += per_frame[std::min<int>(f, frames - 2)];
    EXPECT_NEAR(steps[0][s].item<double>(), sum / 8, 1e-6) << "step " << s;
  }
}

TEST(SpeedFloorReward, PenalisesOnlyStepsBelowTheFloor) {
  // Step 0 still, step 1 at half the floor, step 2 at twice the floor (every joint moves with
  // the root: zero offsets, root velocity along x).
  torch::Tensor pose = torch::zeros({1, 24, 24, 3});
  const double floor = 0.01;  // metres per frame
  pose[0].narrow(0, 8, 8).select(1, 0).select(1, 0).fill_(0.5 * floor);
  pose[0].narrow(0, 16, 8).select(1, 0).select(1, 0).fill_(2.0 * floor);
  torch::Tensor r = SpeedFloorReward(pose, floor);
  EXPECT_NEAR(r[0][0].item<double>(), -1.0, 1e-6);
  EXPECT_NEAR(r[0][1].item<double>(), -0.5, 1e-6);
  EXPECT_NEAR(r[0][2].item<double>(), 0.0, 1e-6);
  torch::Tensor beats = torch::zeros({1, 24});
  torch::Tensor total = DanceReward(pose, beats, {.speed = 2.0, .speed_floor_m_per_frame = floor});
  EXPECT_NEAR(total[0][1].item<double>(), -5.0 - 1.0, 1e-5);
}

}  // namespace
}  // namespace bailando::train
