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

int AutocorrelationFftSize(int win_length) {
  int n = 2;
  while (n < 2 * win_length - 1) n *= 2;
  return n;
}

// Calls column(t, normalised autocorrelation) for t in [t0, t1).
void ForEachColumn(const std::vector<float>& padded, int64_t t0, int64_t t1,
                   AutocorrelationColumn& autocorrelation,
                   const std::function<void(int64_t, const double*)>& column) {
  std::vector<double> acf(autocorrelation.win_length());
  for (int64_t t = t0; t < t1; ++t) {
    autocorrelation.Compute(padded.data() + t, acf.data());
    column(t, acf.data());
  }
}

}  // namespace

AutocorrelationColumn::AutocorrelationColumn(int win_length)
    : win_length_(win_length),
      window_(HannPeriodic(win_length)),
      fft_(AutocorrelationFftSize(win_length)),
      frame_(fft_.size(), 0.0),
      acf_(fft_.size()),
      spectrum_(fft_.num_bins()),
      work_(fft_.size() / 2) {}

void AutocorrelationColumn::Compute(const float* excerpt, double* out) {
  bool silent = true;
  for (int j = 0; j < win_length_; ++j) {
    frame_[j] = excerpt[j] * window_[j];
    silent = silent && frame_[j] == 0.0;
  }
  if (silent) {  // the autocorrelation of zeros is 0, and so is its normalisation
    std::fill(out, out + win_length_, 0.0);
    return;
  }
  fft_.Forward(frame_.data(), spectrum_.data());
  for (Complex& c : spectrum_) c = Complex(std::norm(c), 0.0);
  fft_.Inverse(spectrum_.data(), acf_.data(), work_.data());
  double peak = 0.0;
  for (int l = 0; l < win_length_; ++l) peak = std::max(peak, std::fabs(acf_[l]));
  const double scale = peak < DBL_MIN ? 1.0 : peak;
  for (int l = 0; l < win_length_; ++l) out[l] = acf_[l] / scale;
}

void TempogramColumns(absl::Span<const float> onset, int win_length, int num_threads,
                      const std::function<void(int64_t, const double*)>& column) {
  const int64_t n = static_cast<int64_t>(onset.size());
  if (n == 0) return;
  const std::vector<float> padded = RampPadded(onset, win_length / 2);
  ParallelFor(0, n, num_threads, 64, [&](int64_t t0, int64_t t1) {
    AutocorrelationColumn autocorrelation(win_length);
    ForEachColumn(padded, t0, t1, autocorrelation, column);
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
  // Sums over fixed blocks of columns, then over the blocks in order: the same additions whatever
  // the thread count.
  constexpr int64_t kBlock = 64;
  const int64_t num_blocks = (n + kBlock - 1) / kBlock;
  std::vector<double> partial(static_cast<size_t>(num_blocks) * win_length, 0.0);
  ParallelFor(0, num_blocks, num_threads, 1, [&](int64_t b0, int64_t b1) {
    AutocorrelationColumn autocorrelation(win_length);
    for (int64_t b = b0; b < b1; ++b) {
      double* sum = partial.data() + static_cast<size_t>(b) * win_length;
      ForEachColumn(padded, b * kBlock, std::min(n, (b + 1) * kBlock), autocorrelation,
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
