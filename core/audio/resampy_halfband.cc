// resampy 0.2.2 kaiser_fast halfband decimation (see header).
#include "core/audio/resampy_halfband.h"

#include <cmath>

#include "core/audio/parallel.h"

namespace bailando::audio {
namespace {

constexpr int kZeroCrossings = 16;
constexpr int kTableOversampling = 512;  // resampy 'precision': table entries per zero crossing
constexpr double kRolloff = 0.85;
constexpr double kKaiserBeta = 8.555504641634386;

// Modified Bessel function of the first kind, order 0 (power series; converges fast for |x| < 20).
double BesselI0(double x) {
  const double q = 0.25 * x * x;
  double term = 1.0, sum = 1.0;
  for (int k = 1; k < 200; ++k) {
    term *= q / (static_cast<double>(k) * k);
    sum += term;
    if (term < sum * 1e-17) break;
  }
  return sum;
}

double Sinc(double x) {
  if (x == 0.0) return 1.0;
  const double px = M_PI * x;
  return std::sin(px) / px;
}

}  // namespace

ResampyHalfband::ResampyHalfband() {
  const int half_len = kZeroCrossings * kTableOversampling;  // table index 0 .. half_len
  const double i0_beta = BesselI0(kKaiserBeta);
  for (int j = 0; j < 32; ++j) {
    const int index = j * kTableOversampling / 2;  // every 256th entry: ratio 1/2
    const double zero_crossings = index * (static_cast<double>(kZeroCrossings) / half_len);
    const double ramp = static_cast<double>(index) / half_len;  // Kaiser (n - alpha) / alpha
    const double kaiser = BesselI0(kKaiserBeta * std::sqrt(1.0 - ramp * ramp)) / i0_beta;
    const double table_value = kRolloff * Sinc(kRolloff * zero_crossings) * kaiser;
    taps_[j] = 0.5 * table_value;  // interp_win *= sample_ratio
  }
}

std::vector<float> ResampyHalfband::Decimate(absl::Span<const float> x, int num_threads) const {
  const int64_t n_in = static_cast<int64_t>(x.size());
  std::vector<float> y(n_in / 2);
  ParallelFor(0, static_cast<int64_t>(y.size()), num_threads, 1 << 14, [&](int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t centre = 2 * t;
      float acc = 0.0f;
      // resampy: i < min(n + 1, 32) taps to the left (including the centre) ...
      const int64_t left = std::min<int64_t>(centre + 1, 32);
      for (int64_t i = 0; i < left; ++i) {
        acc = static_cast<float>(acc + taps_[i] * x[centre - i]);
      }
      // ... and k < min(n_in - n - 1, 31) to the right, with weight g[k + 1].
      const int64_t right = std::min<int64_t>(n_in - centre - 1, 31);
      for (int64_t k = 0; k < right; ++k) {
        acc = static_cast<float>(acc + taps_[k + 1] * x[centre + k + 1]);
      }
      y[t] = acc;
    }
  });
  return y;
}

std::vector<float> ResampyHalfband::DownsampleScaled(absl::Span<const float> x, int num_threads) const {
  std::vector<float> y = Decimate(x, num_threads);
  y.resize((x.size() + 1) / 2, 0.0f);  // util.fix_length to ceil(len * 0.5)
  const float sqrt_ratio = static_cast<float>(std::sqrt(0.5));
  for (float& v : y) v /= sqrt_ratio;
  return y;
}

}  // namespace bailando::audio
