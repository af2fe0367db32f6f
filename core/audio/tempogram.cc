// Tempogram columns via zero-padded real FFTs: |FFT(u)|^2 -> inverse FFT = linear autocorrelation
// as long as the FFT size is at least 2 * win_length - 1.
#include "core/audio/tempogram.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <functional>

#include "core/audio/fft.h"
#include "core/audio/window.h"
#include "core/common/parallel_for.h"

namespace bailando::audio {
namespace {

// np.pad(onset, win_length // 2, mode='linear_ramp', end_values=0) in float32: the ramps are
// numpy.linspace(0, edge, pad, endpoint=False) evaluated in float32.
std::vector<float> RampPadded(absl::Span<const float> onset, int pad) {
  const int64_t n = static_cast<int64_t>(onset.size());
  std::vector<float> p(n + 2 * pad, 0.0f);
  const float left_step = onset[0] / static_cast<float>(pad);
  const float right_step = onset[n - 1] / static_cast<float>(pad);
  for (int j = 0; j < pad; ++j) {
    p[j] = static_cast<float>(j) * left_step;
    p[pad + n + j] = static_cast<float>(pad - 1 - j) * right_step;
  }
  std::copy(onset.begin(), onset.end(), p.begin() + pad);
  return p;
}

// Calls column(t, normalised autocorrelation) for t in [t0, t1).
void ForEachColumn(const std::vector<float>& padded, int64_t t0, int64_t t1, int win_length,
                   const std::vector<double>& window, const RealFft& fft,
                   const std::function<void(int64_t, const double*)>& column) {
  const int n_fft = fft.size();
  std::vector<double> frame(n_fft, 0.0), acf(n_fft);  // frame[win_length:] stays 0
  std::vector<Complex> spectrum(fft.num_bins()), work(n_fft / 2);
  for (int64_t t = t0; t < t1; ++t) {
    bool silent = true;
    for (int j = 0; j < win_length; ++j) {
      frame[j] = padded[t + j] * window[j];
      silent = silent && frame[j] == 0.0;
    }
    if (silent) {  // the autocorrelation of zeros is 0, and so is its normalisation
      std::fill(acf.begin(), acf.begin() + win_length, 0.0);
      column(t, acf.data());
      continue;
    }
    fft.Forward(frame.data(), spectrum.data());
    for (Complex& c : spectrum) c = Complex(std::norm(c), 0.0);
    fft.Inverse(spectrum.data(), acf.data(), work.data());
    double peak = 0.0;
    for (int l = 0; l < win_length; ++l) peak = std::max(peak, std::fabs(acf[l]));
    const double scale = peak < DBL_MIN ? 1.0 : peak;
    for (int l = 0; l < win_length; ++l) acf[l] /= scale;
    column(t, acf.data());
  }
}

int AutocorrelationFftSize(int win_length) {
  int n = 2;
  while (n < 2 * win_length - 1) n *= 2;
  return n;
}

}  // namespace

void TempogramColumns(absl::Span<const float> onset, int win_length, int num_threads,
                      const std::function<void(int64_t, const double*)>& column) {
  const int64_t n = static_cast<int64_t>(onset.size());
  if (n == 0) return;
  const std::vector<float> padded = RampPadded(onset, win_length / 2);
  const std::vector<double> window = HannPeriodic(win_length);
  const RealFft fft(AutocorrelationFftSize(win_length));
  ParallelFor(0, n, num_threads, 64, [&](int64_t t0, int64_t t1) {
    ForEachColumn(padded, t0, t1, win_length, window, fft, column);
  });
}

std::vector<double> Tempogram(absl::Span<const float> onset, int win_length, int num_threads) {
  const int64_t n = static_cast<int64_t>(onset.size());
  std::vector<double> out(static_cast<size_t>(win_length) * n, 0.0);
  TempogramColumns(onset, win_length, num_threads, [&](int64_t t, const double* acf) {
    for (int l = 0; l < win_length; ++l) out[static_cast<size_t>(l) * n + t] = acf[l];
  });
  return out;
}

std::vector<double> MeanTempogram(absl::Span<const float> onset, int win_length, int num_threads) {
  const int64_t n = static_cast<int64_t>(onset.size());
  std::vector<double> mean(win_length, 0.0);
  if (n == 0) return mean;
  const std::vector<float> padded = RampPadded(onset, win_length / 2);
  const std::vector<double> window = HannPeriodic(win_length);
  const RealFft fft(AutocorrelationFftSize(win_length));
  // Sums over fixed blocks of columns, then over the blocks in order: the same additions whatever
  // the thread count.
  constexpr int64_t kBlock = 64;
  const int64_t num_blocks = (n + kBlock - 1) / kBlock;
  std::vector<double> partial(static_cast<size_t>(num_blocks) * win_length, 0.0);
  ParallelFor(0, num_blocks, num_threads, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      double* sum = partial.data() + static_cast<size_t>(b) * win_length;
      ForEachColumn(padded, b * kBlock, std::min(n, (b + 1) * kBlock), win_length, window, fft,
                    [&](int64_t, const double* acf) {
                      for (int l = 0; l < win_length; ++l) sum[l] += acf[l];
                    });
    }
  });
  for (int64_t b = 0; b < num_blocks; ++b) {
    for (int l = 0; l < win_length; ++l)
      mean[l] += partial[static_cast<size_t>(b) * win_length + l];
  }
  for (double& m : mean) m /= static_cast<double>(n);
  return mean;
}

}  // namespace bailando::audio
