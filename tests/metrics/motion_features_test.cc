// Kinetic and geometric features: against the original kinetic.py / manual_new.py (through
// metrics_new.calc_and_save_feats) on the reference clips of tests/data/metrics, and by hand.
#include "core/metrics/motion_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/common/constants.h"
#include "tests/metrics/metrics_reference.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {
namespace {

using testing::ReadTestJson;
using testing::ReadTestNpy;
using testing::StatusIs;

TEST(MotionFeatures, EqualTheOriginalOnTheReferenceClips) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json meta, ReadTestJson("metrics/meta.json"));
  ASSERT_OK_AND_ASSIGN(const NpyArray kinetic, ReadTestNpy("metrics/clip_kinetic.npy"));
  ASSERT_OK_AND_ASSIGN(const NpyArray geometric, ReadTestNpy("metrics/clip_geometric.npy"));
  const std::vector<std::string> clips = meta.at("clips").get<std::vector<std::string>>();
  ASSERT_GE(clips.size(), 5u);
  ASSERT_EQ(kinetic.shape, (std::vector<int64_t>{static_cast<int64_t>(clips.size()), 72}));
  ASSERT_EQ(geometric.shape, (std::vector<int64_t>{static_cast<int64_t>(clips.size()), 32}));
  const std::vector<float> k_expected = kinetic.ToFloat(), g_expected = geometric.ToFloat();
  Agreement k_agreement("kinetic features"), g_agreement("geometric features");
  for (size_t c = 0; c < clips.size(); ++c) {
    SCOPED_TRACE(clips[c]);
    ASSERT_OK_AND_ASSIGN(const NpyArray joints, ReadTestNpy("metrics/clips/" + clips[c] + ".npy"));
    ASSERT_EQ(joints.shape.size(), 3u);
    ASSERT_OK_AND_ASSIGN(const MotionFeatures f,
                         ExtractMotionFeatures(joints.ToFloat(), joints.shape[0]));
    for (int i = 0; i < kKineticFeatureDim; ++i) {
      const double e = k_expected[c * kKineticFeatureDim + i];
      EXPECT_LE(k_agreement.Add(f.kinetic[i], e), kReferenceTolerance)
          << "kinetic " << i << ": " << f.kinetic[i] << " vs " << e;
    }
    for (int i = 0; i < kGeometricFeatureDim; ++i) {
      const double e = g_expected[c * kGeometricFeatureDim + i];
      EXPECT_LE(g_agreement.Add(f.geometric[i], e), kReferenceTolerance)
          << "geometric " << i << ": " << f.geometric[i] << " vs " << e;
    }
  }
}

// (frames, 24, 3): joint j at rest at (0.1 j, 0.9 + 0.02 j, -0.05 j) plus a displacement.
std::vector<float> Clip(int64_t frames, double vx, double vy, double vz) {
  std::vector<float> joints(frames * kPoseChannels);
  for (int64_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / kDanceFps;
    for (int j = 0; j < kNumJoints; ++j) {
      float* p = &joints[f * kPoseChannels + 3 * j];
      p[0] = static_cast<float>(0.1 * j + vx * t);
      p[1] = static_cast<float>(0.9 + 0.02 * j + vy * t);
      p[2] = static_cast<float>(-0.05 * j + vz * t);
    }
  }
  return joints;
}

TEST(PrepareFeatureInput, KeepsTwentySecondsRelativeToTheFirstRoot) {
  const std::vector<float> joints = Clip(1300, 0.3, 0.0, 0.1);
  const std::vector<float> p = PrepareFeatureInput(joints, 1300);
  ASSERT_EQ(p.size(), static_cast<size_t>(kFeatureFrames * kPoseChannels));
  EXPECT_EQ(p[0], 0.0f);
  EXPECT_EQ(p[1], 0.0f);  // the height too: the floor is no longer at y = 0
  EXPECT_FLOAT_EQ(p[3 * 5 + 1], 0.1f);
  EXPECT_FLOAT_EQ(p[(kFeatureFrames - 1) * kPoseChannels], 0.3f * 1199.0f / 60.0f);
  EXPECT_EQ(PrepareFeatureInput(joints, 10).size(), static_cast<size_t>(10 * kPoseChannels));
}

TEST(KineticFeatures, ConstantVelocityGivesSquaredSpeeds) {
  // Every joint at (0.6, -0.3, 0.8) m/s: horizontal 0.36 + 0.64 = 1 m^2/s^2, vertical 0.09.
  const std::vector<float> joints = Clip(200, 0.6, -0.3, 0.8);
  ASSERT_OK_AND_ASSIGN(const std::vector<float> f, KineticFeatures(joints, 200));
  ASSERT_EQ(f.size(), 72u);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_NEAR(f[3 * j], 1.0, 1e-3) << j;
    EXPECT_NEAR(f[3 * j + 1], 0.09, 1e-4) << j;
  }
}

TEST(KineticFeatures, EnergyExpenditureKeepsTheOriginalsPrecedenceSlip) {
  // A motionless dancer: the original's v1 = p[k] - p[k-1] / dt is -59 p (dt = 1/60), so the
  // "acceleration" is 59 p / dt = 3540 p and the feature 3540 |p| (metres from the origin, which
  // PrepareFeatureInput puts at the first frame's root), not 0.
  const std::vector<float> still = PrepareFeatureInput(Clip(50, 0, 0, 0), 50);
  ASSERT_OK_AND_ASSIGN(const std::vector<float> f, KineticFeatures(still, 50));
  for (int j = 0; j < kNumJoints; ++j) {
    const double d =
        std::sqrt(std::pow(0.1 * j, 2) + std::pow(0.02 * j, 2) + std::pow(0.05 * j, 2));
    EXPECT_NEAR(f[3 * j + 2], 3540.0 * d, 1e-5 * 3540.0 * d + 1e-6) << j;
    EXPECT_EQ(f[3 * j], 0.0f);
    EXPECT_EQ(f[3 * j + 1], 0.0f);
  }
}

TEST(GeometricFeatures, AStillDancerTriggersNoVelocityFeature) {
  const std::vector<float> still = Clip(30, 0, 0, 0);
  ASSERT_OK_AND_ASSIGN(const std::vector<float> f, GeometricFeatures(still, 30));
  ASSERT_EQ(f.size(), 32u);
  // f_nmove 0-1, f_move 4-5 and 9-11, f_fast 12-13, 21-22, 31.
  for (int i : {0, 1, 4, 5, 9, 10, 11, 12, 13, 21, 22, 31}) EXPECT_EQ(f[i], 0.0f) << i;
  for (float v : f) EXPECT_TRUE(v == 0.0f || v == 1.0f);
}

TEST(GeometricFeatures, SpeedsAreMeasuredAtTheOriginalsHundredTwentyFramesPerSecond) {
  // The root moves at 0.3 m/s. f_fast(root, 2.3 hl) with hl = 0.2568 m fires above 0.591 m/s:
  // with the original's 1/120 s a frame the root's 0.3 m/s reads as 0.6 m/s and fires.
  const std::vector<float> slow = Clip(30, 0.3, 0, 0);
  ASSERT_OK_AND_ASSIGN(const std::vector<float> f, GeometricFeatures(slow, 30));
  EXPECT_EQ(f[31], 1.0f);
  const std::vector<float> slower = Clip(30, 0.29, 0, 0);
  ASSERT_OK_AND_ASSIGN(const std::vector<float> g, GeometricFeatures(slower, 30));
  EXPECT_EQ(g[31], 0.0f);
}

TEST(MotionFeatures, RejectBadSizes) {
  const std::vector<float> two = Clip(2, 0, 0, 0);
  EXPECT_THAT(ExtractMotionFeatures(two, 2),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("at least 3")));
  EXPECT_THAT(KineticFeatures(two, 3), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(GeometricFeatures(two, 1), StatusIs(absl::StatusCode::kInvalidArgument));
  ASSERT_OK_AND_ASSIGN(const std::vector<float> g, GeometricFeatures(two, 2));
  EXPECT_EQ(g.size(), 32u);
}

}  // namespace
}  // namespace bailando::metrics
