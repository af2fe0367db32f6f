// Sliding medians and border index maps against brute force (sort each mirrored window).
#include "core/audio/median_filter.h"

#include <algorithm>
#include <random>
#include <vector>

#include "core/audio/padding.h"
#include "gtest/gtest.h"

namespace bailando::audio {
namespace {

TEST(PaddingTest, ReflectMatchesNumpyPadReflect) {
  // np.pad(np.arange(5), 12, mode='reflect') starts 4 3 2 1 0 1 2 3 4 3 2 1 | 0 1 2 3 4 | 3 2 1 0 1
  // ...
  const int64_t expected_left[] = {4, 3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1};
  for (int j = 0; j < 12; ++j) EXPECT_EQ(ReflectIndex(j - 12, 5), expected_left[j]) << j;
  const int64_t expected_right[] = {3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1, 0};
  for (int j = 0; j < 12; ++j) EXPECT_EQ(ReflectIndex(5 + j, 5), expected_right[j]) << j;
  EXPECT_EQ(ReflectIndex(-3, 1), 0);
}

TEST(PaddingTest, SymmetricRepeatsTheEdge) {
  // scipy.ndimage 'reflect': d c b a | a b c d | d c b a
  const int64_t expected[] = {3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0};
  for (int j = 0; j < 13; ++j) EXPECT_EQ(SymmetricIndex(j - 4, 4), expected[j]) << j;
  EXPECT_EQ(SymmetricIndex(-1, 1), 0);
  EXPECT_EQ(SymmetricIndex(7, 1), 0);
}

float BruteMedian(const std::vector<float>& x, int64_t i, int size) {
  std::vector<float> w;
  for (int j = -size / 2; j <= size / 2; ++j)
    w.push_back(x[SymmetricIndex(i + j, static_cast<int64_t>(x.size()))]);
  std::sort(w.begin(), w.end());
  return w[size / 2];
}

// Values with many ties (quantised) and zeros, like silent spectrogram regions.
std::vector<float> TestData(int64_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> q(0, 12);
  std::vector<float> x(n);
  for (float& v : x) v = q(rng) < 3 ? 0.0f : q(rng) * 0.25f;
  return x;
}

class MedianFilterTest : public ::testing::TestWithParam<std::tuple<int64_t, int>> {};

TEST_P(MedianFilterTest, RowMatchesBruteForce) {
  const auto [n, size] = GetParam();
  const std::vector<float> x = TestData(n, static_cast<uint32_t>(n * 100 + size));
  std::vector<float> out(n);
  MedianFilterRow(x.data(), n, size, out.data());
  for (int64_t i = 0; i < n; ++i)
    ASSERT_EQ(out[i], BruteMedian(x, i, size)) << "n=" << n << " size=" << size << " i=" << i;
}

TEST_P(MedianFilterTest, ColumnsMatchBruteForceForAnyRowRange) {
  const auto [rows, size] = GetParam();
  const int64_t cols = 5;
  const std::vector<float> x = TestData(rows * cols, static_cast<uint32_t>(rows * 7 + size));
  for (int64_t begin : {int64_t{0}, rows / 3}) {
    const int64_t end = rows;
    std::vector<float> out((end - begin) * cols);
    MedianFilterColumns(x.data(), rows, cols, size, begin, end, out.data());
    for (int64_t c = 0; c < cols; ++c) {
      std::vector<float> column(rows);
      for (int64_t r = 0; r < rows; ++r) column[r] = x[r * cols + c];
      for (int64_t r = begin; r < end; ++r) {
        ASSERT_EQ(out[(r - begin) * cols + c], BruteMedian(column, r, size))
            << "r=" << r << " c=" << c;
      }
    }
  }
}

// Lengths below, at and above the kernel (multiple reflections), kernels on both code paths
// (<= 32 taps: fixed-slot windows; 33: generic).
INSTANTIATE_TEST_SUITE_P(Sizes, MedianFilterTest,
                         ::testing::Combine(::testing::Values(1, 2, 3, 15, 31, 32, 100, 1025),
                                            ::testing::Values(1, 3, 5, 31, 33)));

TEST(MedianFilterTest, RandomFloatsWithKernel31) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> x(4000);
  for (float& v : x) v = u(rng);
  std::vector<float> out(x.size());
  MedianFilterRow(x.data(), static_cast<int64_t>(x.size()), 31, out.data());
  for (size_t i = 0; i < x.size(); ++i)
    ASSERT_EQ(out[i], BruteMedian(x, static_cast<int64_t>(i), 31)) << i;
}

}  // namespace
}  // namespace bailando::audio
