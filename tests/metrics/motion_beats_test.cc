// Motion beats: mean joint speed, scipy's gaussian_filter1d (reflect mode) by hand, strict minima.
#include "core/metrics/motion_beats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace bailando::metrics {
namespace {

TEST(MeanJointSpeed, AveragesEuclideanStepsOverJoints) {
  // Two frames; joint 0 moves (3, 4, 0) = 5, joint 1 moves 2 along y, the rest stay.
  std::vector<float> joints(2 * 72, 0.0f);
  joints[72 + 0] = 3;
  joints[72 + 1] = 4;
  joints[72 + 3 + 1] = 2;
  std::vector<double> speed = MeanJointSpeed(joints.data(), 2);
  ASSERT_EQ(speed.size(), 1u);
  EXPECT_NEAR(speed[0], (5.0 + 2.0) / 24.0, 1e-12);
}

TEST(GaussianFilter1d, ReflectModeByHand) {
  // sigma 0.5: radius int(4 * 0.5 + 0.5) = 2, weights ∝ exp(-2 k^2).
  const double w0 = 1, w1 = std::exp(-2.0), w2 = std::exp(-8.0), sum = w0 + 2 * w1 + 2 * w2;
  // x = 1 2 3 extended half-sample symmetric: (2 1 | 1 2 3 | 3 2).
  std::vector<double> out = GaussianFilter1d({1, 2, 3}, 0.5);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NEAR(out[0], (w0 * 1 + w1 * (1 + 2) + w2 * (2 + 3)) / sum, 1e-12);
  EXPECT_NEAR(out[1], (w0 * 2 + w1 * (1 + 3) + w2 * (1 + 3)) / sum, 1e-12);
  EXPECT_NEAR(out[2], (w0 * 3 + w1 * (2 + 3) + w2 * (1 + 2)) / sum, 1e-12);
}

TEST(GaussianFilter1d, RadiusLongerThanTheSignalWrapsTheReflection) {
  // sigma 5 (radius 20) on 3 samples: the extension repeats with period 6: ... 3 2 1 | 1 2 3 | 3 2
  // 1 ...
  std::vector<double> x = {1, 2, 3};
  std::vector<double> out = GaussianFilter1d(x, 5.0);
  double expected = 0, total = 0;
  for (int k = -20; k <= 20; ++k) {
    const double w = std::exp(-0.5 * k * k / 25.0);
    int m = ((0 + k) % 6 + 6) % 6;
    expected += w * x[m < 3 ? m : 5 - m];
    total += w;
  }
  EXPECT_NEAR(out[0], expected / total, 1e-12);
  // A constant stays constant and the filter preserves the mean of a symmetric signal.
  for (double v : GaussianFilter1d(std::vector<double>(50, 2.5), 5.0)) EXPECT_NEAR(v, 2.5, 1e-12);
}

TEST(StrictLocalMinima, EndsAndPlateausNeverCount) {
  EXPECT_EQ(StrictLocalMinima({0, 1, 0, 2, 2, 1, 1, 3, 0}), (std::vector<int64_t>{2}));
  EXPECT_TRUE(StrictLocalMinima({1, 2}).empty());
  EXPECT_EQ(StrictLocalMinima({3, 1, 2, 0, 5}), (std::vector<int64_t>{1, 3}));
}

TEST(MotionBeats, FindsTheSpeedMinimaOfAnOscillation) {
  // Every joint moves along x with speed 0.01 (1 - cos(2 pi (f - 10) / 40)): zero at f = 10, 50,
  // ...
  const int64_t frames = 200;
  std::vector<float> joints(frames * 72, 0.0f);
  double x = 0;
  for (int64_t f = 0; f < frames; ++f) {
    for (int j = 0; j < 24; ++j) joints[f * 72 + 3 * j] = static_cast<float>(x);
    x += 0.01 * (1.0 - std::cos(2 * M_PI * (static_cast<double>(f) - 10.0) / 40.0));
  }
  std::vector<int64_t> beats = MotionBeats(joints.data(), frames);
  ASSERT_EQ(beats.size(), 5u);
  // The filter's reflection at the ends may move the first and last minimum a little.
  for (size_t i = 0; i < beats.size(); ++i)
    EXPECT_NEAR(beats[i], 10 + 40 * static_cast<int64_t>(i), 2);
  EXPECT_EQ(beats[2], 90);
}

}  // namespace
}  // namespace bailando::metrics
