// The CQT decimator: bit-exact against a literal transcription of resampy 0.2.2's interpolation
// loop at ratio 1/2 (scalar, skipping out-of-range taps), and the filter's known properties.
#include "core/audio/resampy_halfband.h"

#include <cmath>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace bailando::audio {
namespace {

// resampy.interpn.resample_f with sample_ratio 0.5 and num_table 512: index_step 256, eta 0, so the
// weights are interp_win[256 i] (left, centre included) and interp_win[256 (k + 1)] (right).
std::vector<float> ResampyLoop(const std::vector<float>& x, const std::array<double, 32>& g) {
  const int64_t n_orig = static_cast<int64_t>(x.size());
  std::vector<float> y(n_orig / 2, 0.0f);
  for (int64_t t = 0; t < static_cast<int64_t>(y.size()); ++t) {
    const int64_t n = 2 * t;
    const int64_t i_max = std::min<int64_t>(n + 1, 32);
    for (int64_t i = 0; i < i_max; ++i) y[t] = static_cast<float>(y[t] + g[i] * x[n - i]);
    const int64_t k_max = std::min<int64_t>(n_orig - n - 1, 31);
    for (int64_t k = 0; k < k_max; ++k) y[t] = static_cast<float>(y[t] + g[k + 1] * x[n + k + 1]);
  }
  return y;
}

TEST(ResampyHalfbandTest, BitExactWithResampysLoopForAnyLengthAndThreads) {
  const ResampyHalfband halfband;
  std::mt19937 rng(11);
  std::normal_distribution<float> g(0.0f, 0.3f);
  for (int64_t n : {2, 3, 17, 63, 64, 65, 1000, 40001}) {
    std::vector<float> x(n);
    for (float& v : x) v = g(rng);
    const std::vector<float> expected = ResampyLoop(x, halfband.taps());
    for (int threads : {1, 2, 3}) {
      const std::vector<float> y = halfband.Decimate(x, threads);
      ASSERT_EQ(y.size(), expected.size());
      for (size_t i = 0; i < y.size(); ++i) ASSERT_EQ(y[i], expected[i]) << "n=" << n << " i=" << i;
    }
  }
}

TEST(ResampyHalfbandTest, TapsAreResampysKaiserFastTable) {
  const ResampyHalfband halfband;
  const auto& g = halfband.taps();
  // resampy 0.2.2 data/kaiser_fast.npz, half_window[256 j], times the ratio 1/2.
  const std::pair<int, double> table[] = {{1, 0.6166043268285959},    {2, 0.1422564402710741},
                                          {3, -0.1557509303598279},   {7, 0.005874102559630261},
                                          {16, 0.008008591740126265}, {31, -3.705156545068236e-05}};
  EXPECT_DOUBLE_EQ(g[0], 0.5 * 0.85);
  // Within two ulps: the table was built by scipy, these taps by this file's Bessel series.
  for (const auto& [j, value] : table) EXPECT_NEAR(g[j], 0.5 * value, 3e-16) << j;
  double sum = g[0];
  for (int j = 1; j < 32; ++j) sum += 2 * g[j];
  EXPECT_NEAR(sum, 1.0000281, 1e-7);  // docs/feature-spec.md section 8.2
}

TEST(ResampyHalfbandTest, DownsampleScaledPadsToCeilAndScales) {
  const ResampyHalfband halfband;
  const std::vector<float> x(101, 0.5f);
  const std::vector<float> y = halfband.DownsampleScaled(x, 1);
  ASSERT_EQ(y.size(), 51u);  // ceil(101 / 2)
  EXPECT_EQ(y[50], 0.0f);    // fix_length's zero padding
  const std::vector<float> raw = halfband.Decimate(x, 1);
  EXPECT_EQ(y[25], raw[25] / static_cast<float>(std::sqrt(0.5)));
}

}  // namespace
}  // namespace bailando::audio
