// STFT framing (reflect padding, bins) and the overlap-add inverse.
#include "core/audio/stft.h"

#include <cmath>
#include <vector>

#include "core/audio/window.h"
#include "gtest/gtest.h"

namespace bailando::audio {
namespace {

TEST(StftTest, FrameCountAndPeakBin) {
  EXPECT_EQ(NumStftFrames(115199, 512),
            225);  // docs/feature-spec.md section 0, item 3: 30 s at 48 kHz -> 3840 Hz
  EXPECT_EQ(NumStftFrames(1024, 512), 3);
  const Stft stft(2048, 512, StftWindow::kHann);
  std::vector<float> y(8192);
  const double sr = 3840, f = 100 * sr / 2048;  // exactly bin 100
  for (size_t i = 0; i < y.size(); ++i) y[i] = static_cast<float>(std::cos(2 * M_PI * f * i / sr));
  std::vector<double> work(2048);
  std::vector<Complex> spectrum(stft.num_bins());
  stft.Frame(y, 8, work.data(), spectrum.data());
  int peak = 0;
  for (int k = 0; k < stft.num_bins(); ++k) {
    if (std::abs(spectrum[k]) > std::abs(spectrum[peak])) peak = k;
  }
  EXPECT_EQ(peak, 100);
  EXPECT_NEAR(std::abs(spectrum[100]), 0.25 * 2048, 1e-3);  // Hann main lobe: N/4 per side
}

TEST(StftTest, FirstFrameUsesNumpyReflectPadding) {
  const Stft stft(8, 4, StftWindow::kRectangular);
  const std::vector<float> y = {1, 2, 3, 4, 5, 6};
  std::vector<double> work(8);
  std::vector<Complex> spectrum(stft.num_bins());
  stft.Frame(y, 0, work.data(), spectrum.data());
  // Frame 0 is y[-4..3] = 5 4 3 2 | 1 2 3 4, so its DC bin is the sum 24.
  EXPECT_NEAR(spectrum[0].real(), 24.0, 1e-12);
}

TEST(StftTest, InverseOfTheUnmodifiedStftReconstructsTheSignal) {
  const int n_fft = 2048, hop = 512;
  const Stft stft(n_fft, hop, StftWindow::kHann);
  const InverseStft istft(n_fft, hop);
  std::vector<float> y(20000);
  for (size_t i = 0; i < y.size(); ++i)
    y[i] = static_cast<float>(std::sin(0.013 * i) + 0.3 * std::sin(0.41 * i));
  const int64_t frames = NumStftFrames(static_cast<int64_t>(y.size()), hop);
  const int64_t out_len = hop * (frames - 1);
  std::vector<float> out(out_len, 0.0f);
  std::vector<double> work(n_fft), frame(n_fft);
  std::vector<Complex> spectrum(stft.num_bins()), ifft_work(n_fft / 2);
  for (int64_t t = 0; t < frames; ++t) {
    stft.Frame(y, t, work.data(), spectrum.data());
    istft.SynthesizeFrame(spectrum.data(), frame.data(), ifft_work.data());
    istft.AddFrame(frame.data(), t, out.data(), 0, 0, out_len);
  }
  istft.Normalize(out.data(), 0, out_len, frames);
  double err = 0;
  for (int64_t i = 0; i < out_len; ++i)
    err = std::max(err, std::fabs(out[i] - static_cast<double>(y[i])));
  EXPECT_LT(err, 1e-6);
}

TEST(StftTest, Complex64MagnitudeIsNumpysFormula) {
  EXPECT_EQ(Complex64Magnitude(Complex(3, 4)), 5.0f);
  EXPECT_EQ(Complex64Magnitude(Complex(0, 0)), 0.0f);
  EXPECT_EQ(Complex64Magnitude(Complex(0, -2)), 2.0f);
  const float re = 0.3f, im = 0.7f;
  const float ratio = re / im;
  EXPECT_EQ(Complex64Magnitude(Complex(re, im)), im * std::sqrt(std::fma(ratio, ratio, 1.0f)));
}

TEST(WindowTest, HannPeriodicAndSymmetric) {
  const std::vector<double> p = HannPeriodic(4);
  EXPECT_DOUBLE_EQ(p[0], 0.0);
  EXPECT_DOUBLE_EQ(p[1], 0.5);
  EXPECT_DOUBLE_EQ(p[2], 1.0);
  const std::vector<double> s = HannSymmetric(5);
  EXPECT_NEAR(s[1], 0.5, 1e-16);
  EXPECT_DOUBLE_EQ(s[4], 0.0);
}

}  // namespace
}  // namespace bailando::audio
