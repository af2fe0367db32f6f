// The double-precision FFTs against a direct long-double DFT, for every size the pipeline uses.
#include "core/audio/fft.h"

#include <cmath>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace bailando::audio {
namespace {

using LongComplex = std::complex<long double>;

std::vector<LongComplex> NaiveDft(const std::vector<Complex>& x, int sign) {
  const size_t n = x.size();
  std::vector<LongComplex> out(n);
  const long double pi = std::acos(-1.0L);
  std::vector<LongComplex> roots(n);  // e^{sign 2 pi i j / n}
  for (size_t j = 0; j < n; ++j) {
    const long double angle = sign * 2 * pi * static_cast<long double>(j) / n;
    roots[j] = LongComplex(std::cos(angle), std::sin(angle));
  }
  for (size_t k = 0; k < n; ++k) {
    LongComplex acc = 0;
    for (size_t m = 0; m < n; ++m)
      acc += LongComplex(x[m].real(), x[m].imag()) * roots[(k * m) % n];
    out[k] = acc;
  }
  return out;
}

std::vector<Complex> RandomComplex(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::vector<Complex> x(n);
  for (auto& v : x) v = Complex(g(rng), g(rng));
  return x;
}

// Max |a - b| relative to the largest |b|.
double RelativeError(const std::vector<Complex>& a, const std::vector<LongComplex>& b) {
  long double err = 0, scale = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    err = std::max(err, std::abs(LongComplex(a[i].real(), a[i].imag()) - b[i]));
    scale = std::max(scale, std::abs(b[i]));
  }
  return static_cast<double>(err / scale);
}

class FftSizeTest : public ::testing::TestWithParam<int> {};

TEST_P(FftSizeTest, ComplexForwardAndInverseMatchTheDft) {
  const int n = GetParam();
  const ComplexFft fft(n);
  const std::vector<Complex> x = RandomComplex(n, 7 + n);
  std::vector<Complex> y = x;
  fft.Forward(y.data());
  EXPECT_LT(RelativeError(y, NaiveDft(x, -1)), 1e-14) << n;
  y = x;
  fft.Inverse(y.data());
  EXPECT_LT(RelativeError(y, NaiveDft(x, +1)), 1e-14) << n;
}

TEST_P(FftSizeTest, RealForwardIsTheHalfSpectrumAndInverseRoundTrips) {
  const int n = GetParam();
  if (n < 2) GTEST_SKIP();
  const RealFft fft(n);
  std::mt19937 rng(n);
  std::normal_distribution<double> g;
  std::vector<double> x(n);
  for (double& v : x) v = g(rng);
  std::vector<Complex> spectrum(fft.num_bins());
  fft.Forward(x.data(), spectrum.data());
  std::vector<Complex> xc(x.begin(), x.end());
  std::vector<LongComplex> ref = NaiveDft(xc, -1);
  ref.resize(fft.num_bins());
  EXPECT_LT(RelativeError(spectrum, ref), 1e-14) << n;
  EXPECT_EQ(spectrum[0].imag(), 0.0);
  EXPECT_EQ(spectrum[n / 2].imag(), 0.0);

  std::vector<double> back(n);
  std::vector<Complex> work(n / 2);
  fft.Inverse(spectrum.data(), back.data(), work.data());
  double err = 0;
  for (int i = 0; i < n; ++i) err = std::max(err, std::fabs(back[i] - x[i]));
  EXPECT_LT(err, 1e-13) << n;
}

TEST(RealFftTest, InverseIgnoresImaginaryPartsOfDcAndNyquistLikePocketfft) {
  const RealFft fft(8);
  std::vector<Complex> spectrum(5, Complex(0, 0));
  spectrum[0] = Complex(8.0, 3.0);  // imaginary parts must not leak into the signal
  spectrum[4] = Complex(0.0, -2.0);
  std::vector<double> out(8);
  std::vector<Complex> work(4);
  fft.Inverse(spectrum.data(), out.data(), work.data());
  for (double v : out) EXPECT_NEAR(v, 1.0, 1e-15);
}

INSTANTIATE_TEST_SUITE_P(PowersOfTwo, FftSizeTest,
                         ::testing::Values(1, 2, 4, 8, 16, 64, 128, 256, 512, 1024, 2048));

}  // namespace
}  // namespace bailando::audio
