// resampy 0.2.2 kaiser_fast halfband decimation (see header).
#include "core/audio/resampy_halfband.h"

#include <algorithm>
#include <cmath>

#include "core/common/cpu_dispatch.h"
#include "core/common/parallel_for.h"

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

// Outputs [t0, t1) from the padded even/odd streams (see Decimate). Cloned for AVX, where the
// float -> double -> float accumulation runs four lanes wide; the arithmetic is the same IEEE
// operations either way.
BAILANDO_TARGET_CLONES("avx", "default")
void DecimateRange(const double* taps, const float* e, const float* o, int64_t t0, int64_t t1,
                   float* y) {
  constexpr int kBlock = 8;
  for (int64_t tb = t0; tb < t1; tb += kBlock) {
    const int lanes = static_cast<int>(std::min<int64_t>(kBlock, t1 - tb));
    float acc[kBlock] = {};
    // resampy's order: the centre and 31 taps to the left (x[2t], x[2t-1], ..., x[2t-31]) ...
    for (int j = 0; j < 32; ++j) {
      const double g = taps[j];
      const float* src = (j % 2 == 0 ? e - j / 2 : o - (j + 1) / 2) + tb;
      for (int l = 0; l < kBlock; ++l) acc[l] = static_cast<float>(acc[l] + g * src[l]);
    }
    // ... then 31 taps to the right (x[2t+1], ..., x[2t+31]), weights g[1..31].
    for (int j = 1; j < 32; ++j) {
      const double g = taps[j];
      const float* src = (j % 2 == 0 ? e + j / 2 : o + (j - 1) / 2) + tb;
      for (int l = 0; l < kBlock; ++l) acc[l] = static_cast<float>(acc[l] + g * src[l]);
    }
    for (int l = 0; l < lanes; ++l) y[tb + l] = acc[l];
  }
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
  const int64_t n_out = n_in / 2;
  std::vector<float> y(n_out);
  // Even and odd input samples, each zero-padded on both sides: tap j of output t reads
  // x[2t - j], i.e. even[t - j/2] for even j and odd[t - (j+1)/2] for odd j, so every tap reads a
  // contiguous run over t and blocks of outputs vectorise. Padding zeros stand for the samples
  // resampy skips; adding weight * 0 leaves a float32 accumulator unchanged, so skipping and
  // padding give identical results.
  constexpr int64_t kPad = 32;  // >= 31/2 + 1 on the left, >= 15 + block - 1 on the right
  const int64_t half_len = (n_in + 1) / 2;
  std::vector<float> even(half_len + 2 * kPad, 0.0f), odd(half_len + 2 * kPad, 0.0f);
  for (int64_t i = 0; i < n_in; ++i) (i % 2 == 0 ? even : odd)[kPad + i / 2] = x[i];
  const float* e = even.data() + kPad;
  const float* o = odd.data() + kPad;
  ParallelFor(0, n_out, num_threads, 1 << 14,
              [&](int64_t t0, int64_t t1) { DecimateRange(taps_.data(), e, o, t0, t1, y.data()); });
  return y;
}

std::vector<float> ResampyHalfband::DownsampleScaled(absl::Span<const float> x,
                                                     int num_threads) const {
  std::vector<float> y = Decimate(x, num_threads);
  y.resize((x.size() + 1) / 2, 0.0f);  // util.fix_length to ceil(len * 0.5)
  const float sqrt_ratio = static_cast<float>(std::sqrt(0.5));
  for (float& v : y) v /= sqrt_ratio;
  return y;
}

}  // namespace bailando::audio
