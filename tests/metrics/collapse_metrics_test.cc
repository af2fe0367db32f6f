// Frozen windows, joint speed and distinct codes: the window rule and the units, by construction.
#include "core/metrics/collapse_metrics.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/common/constants.h"

namespace bailando::metrics {
namespace {

// (frames, 24, 3) where every joint moves along x with speed_mps[f] between frames f and f + 1.
std::vector<float> MovingClip(const std::vector<double>& speed_mps) {
  const int64_t frames = static_cast<int64_t>(speed_mps.size()) + 1;
  std::vector<float> joints(frames * kPoseChannels, 0.0f);
  double x = 0;
  for (int64_t f = 0; f < frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      joints[f * kPoseChannels + 3 * j] = static_cast<float>(x + 0.1 * j);
      joints[f * kPoseChannels + 3 * j + 1] = static_cast<float>(0.05 * j);
    }
    if (f + 1 < frames) x += speed_mps[f] / kDanceFps;
  }
  return joints;
}

TEST(WindowMeanSpeeds, NonOverlappingWindowsFromFrameZeroDropTheTrailingPart) {
  // 300 frames at 0.5 m/s: windows [0, 120) and [120, 240); frames 240..299 are dropped.
  const std::vector<float> clip = MovingClip(std::vector<double>(299, 0.5));
  const std::vector<double> speeds = WindowMeanSpeeds(clip, 300);
  ASSERT_EQ(speeds.size(), 2u);
  for (double s : speeds) EXPECT_NEAR(s, 0.5, 1e-4);
  // Exactly 240 frames: still two windows; 239: one.
  EXPECT_EQ(WindowMeanSpeeds(clip, 240).size(), 2u);
  EXPECT_EQ(WindowMeanSpeeds(clip, 239).size(), 1u);
}

TEST(WindowMeanSpeeds, AWindowSeesOnlyTheStepsBetweenItsOwnFrames) {
  // Still, except one 1 m jump between frames 119 and 120: no window contains that step.
  std::vector<double> speed(239, 0.0);
  speed[119] = 60.0;
  const std::vector<float> clip = MovingClip(speed);
  const std::vector<double> speeds = WindowMeanSpeeds(clip, 240);
  ASSERT_EQ(speeds.size(), 2u);
  EXPECT_EQ(speeds[0], 0.0);
  EXPECT_EQ(speeds[1], 0.0);
  // The jump one step later lies inside the second window: 60 m/s over 1 of its 119 steps.
  speed[119] = 0.0;
  speed[120] = 60.0;
  const std::vector<double> later = WindowMeanSpeeds(MovingClip(speed), 240);
  EXPECT_NEAR(later[1], 60.0 / 119.0, 1e-5);
}

TEST(WindowMeanSpeeds, AClipShorterThanTwoSecondsIsOneWindow) {
  const std::vector<float> clip = MovingClip(std::vector<double>(89, 0.05));
  const std::vector<double> speeds = WindowMeanSpeeds(clip, 90);
  ASSERT_EQ(speeds.size(), 1u);
  EXPECT_NEAR(speeds[0], 0.05, 1e-5);
  EXPECT_TRUE(WindowMeanSpeeds(clip, 1).empty());
}

TEST(CountFrozenWindows, CountsWindowsBelowATenthOfAMetrePerSecond) {
  // Window 0 still, window 1 at 0.5 m/s, window 2 at 0.09 m/s, window 3 at 0.11 m/s, 30 frames
  // of a partial window (dropped).
  std::vector<double> speed;
  for (double v : {0.0, 0.5, 0.09, 0.11}) speed.insert(speed.end(), 120, v);
  speed.insert(speed.end(), 29, 0.0);
  const std::vector<float> clip = MovingClip(speed);
  const FrozenWindows frozen = CountFrozenWindows(clip, 510);
  EXPECT_EQ(frozen.windows, 4);
  EXPECT_EQ(frozen.frozen, 2);
  // Short clips: one window.
  const std::vector<float> slow = MovingClip(std::vector<double>(59, 0.02));
  EXPECT_EQ(CountFrozenWindows(slow, 60).windows, 1);
  EXPECT_EQ(CountFrozenWindows(slow, 60).frozen, 1);
}

TEST(JointSpeedSum, IsTheMeanOverJointsInMetresPerSecondSummedOverSteps) {
  std::vector<double> speed(99, 0.3);
  speed[0] = 1.2;
  const std::vector<float> clip = MovingClip(speed);
  const SpeedSum s = JointSpeedSum(clip, 100);
  EXPECT_EQ(s.steps, 99);
  EXPECT_NEAR(s.sum, 98 * 0.3 + 1.2, 1e-4);
  // One joint only moving: the mean over the 24 joints.
  std::vector<float> one(2 * kPoseChannels, 0.0f);
  one[kPoseChannels + 3 * 5 + 2] = 0.24f;  // joint 5 moves 0.24 m along z in one frame
  const SpeedSum o = JointSpeedSum(one, 2);
  EXPECT_NEAR(o.sum, 0.24 * kDanceFps / kNumJoints, 1e-6);
  EXPECT_EQ(JointSpeedSum(one, 1).steps, 0);
}

TEST(DistinctCodes, CountsDistinctValues) {
  EXPECT_EQ(DistinctCodes(std::vector<int64_t>{3, 1, 3, 2, 1, 3}), 3);
  EXPECT_EQ(DistinctCodes(std::vector<int64_t>{7, 7, 7}), 1);
  EXPECT_EQ(DistinctCodes(std::vector<int64_t>{}), 0);
}

}  // namespace
}  // namespace bailando::metrics
