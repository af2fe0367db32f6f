// STFT analysis frames, magnitude spectrogram and the overlap-add inverse (see stft.h).
#include "core/audio/stft.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "core/audio/padding.h"
#include "core/audio/window.h"
#include "core/common/cpu_dispatch.h"
#include "core/common/parallel_for.h"

namespace bailando::audio {

int64_t NumStftFrames(int64_t num_samples, int hop_length) { return 1 + num_samples / hop_length; }

Stft::Stft(int n_fft, int hop_length, StftWindow window)
    : n_fft_(n_fft),
      hop_length_(hop_length),
      window_(window == StftWindow::kHann ? HannPeriodic(n_fft) : std::vector<double>()),
      fft_(n_fft) {}

void Stft::Frame(absl::Span<const float> y, int64_t t, double* work, Complex* out) const {
  const int64_t n = static_cast<int64_t>(y.size());
  const int64_t base = t * hop_length_ - n_fft_ / 2;
  if (base >= 0 && base + n_fft_ <= n) {
    for (int j = 0; j < n_fft_; ++j) work[j] = y[base + j];
  } else {
    for (int j = 0; j < n_fft_; ++j) work[j] = y[ReflectIndex(base + j, n)];
  }
  if (!window_.empty()) {
    for (int j = 0; j < n_fft_; ++j) work[j] *= window_[j];
  }
  fft_.Forward(work, out);
}

namespace {

// numpy 1.24's SIMD complex64 absolute (the loop x86-64 builds run): larger * sqrt(1 + r^2),
// r = smaller / larger, with a fused multiply-add; it differs from hypotf in ~1/4 of cases.
// Branch-free so that it vectorises; exact for finite input (spectra here always are), and
// |0| = 0, |inf| = inf like numpy.
inline float NumpyComplex64Abs(float re, float im) {
  re = std::fabs(re);
  im = std::fabs(im);
  const float larger = std::max(re, im), smaller = std::min(re, im);
  const float ratio = smaller / (larger > 0.0f ? larger : 1.0f);
  return larger * std::sqrt(std::fma(ratio, ratio, 1.0f));
}

}  // namespace

float Complex64Magnitude(const Complex& z) {
  return NumpyComplex64Abs(static_cast<float>(z.real()), static_cast<float>(z.imag()));
}

// std::fma is one instruction on FMA hardware and a libm call elsewhere; the clone keeps the
// common case fast, and both compute the same correctly rounded fused result.
BAILANDO_TARGET_CLONES("fma", "default")
void Complex64Magnitudes(const Complex* z, int n, float* out) {
  for (int k = 0; k < n; ++k) {
    out[k] = NumpyComplex64Abs(static_cast<float>(z[k].real()), static_cast<float>(z[k].imag()));
  }
}

void ComputeMagnitudeSpectrogram(absl::Span<const float> y, const Stft& stft, int num_threads,
                                 Spectrogram* out) {
  Spectrogram& s = *out;
  s.num_frames = NumStftFrames(static_cast<int64_t>(y.size()), stft.hop_length());
  s.num_bins = stft.num_bins();
  s.values.resize(static_cast<size_t>(s.num_frames) * s.num_bins);
  ParallelFor(0, s.num_frames, num_threads, 16, [&](int64_t t0, int64_t t1) {
    std::vector<double> work(stft.n_fft());
    std::vector<Complex> spectrum(stft.num_bins());
    for (int64_t t = t0; t < t1; ++t) {
      stft.Frame(y, t, work.data(), spectrum.data());
      Complex64Magnitudes(spectrum.data(), s.num_bins, s.frame(t));
    }
  });
}

Spectrogram MagnitudeSpectrogram(absl::Span<const float> y, const Stft& stft, int num_threads) {
  Spectrogram s;
  ComputeMagnitudeSpectrogram(y, stft, num_threads, &s);
  return s;
}

InverseStft::InverseStft(int n_fft, int hop_length)
    : n_fft_(n_fft), hop_length_(hop_length), window_(HannPeriodic(n_fft)), fft_(n_fft) {
  window_squared_.resize(n_fft);
  for (int j = 0; j < n_fft; ++j) window_squared_[j] = window_[j] * window_[j];
}

void InverseStft::SynthesizeFrame(const Complex* spectrum, double* frame, Complex* work) const {
  fft_.Inverse(spectrum, frame, work);
  for (int j = 0; j < n_fft_; ++j) frame[j] *= window_[j];
}

void InverseStft::AddFrame(const double* frame, int64_t t, float* out, int64_t out_begin,
                           int64_t lo, int64_t hi) const {
  const int64_t start = t * hop_length_ - n_fft_ / 2;  // output index of frame[0]
  const int64_t j0 = std::max<int64_t>(0, lo - start);
  const int64_t j1 = std::min<int64_t>(n_fft_, hi - start);
  for (int64_t j = j0; j < j1; ++j) {
    float& o = out[start + j - out_begin];
    o = static_cast<float>(static_cast<double>(o) + frame[j]);
  }
}

void InverseStft::Normalize(float* out, int64_t lo, int64_t hi, int64_t num_frames) const {
  // librosa's window_sumsquare: a float32 buffer that every frame adds its squared window to, in
  // frame order. Away from both ends every sample gets n_fft / hop terms and the sum depends only
  // on (n mod hop), so those are computed once.
  const int64_t per_sample = n_fft_ / hop_length_;
  std::vector<float> interior(hop_length_);
  for (int r = 0; r < hop_length_; ++r) {
    float sum = 0.0f;
    for (int64_t k = per_sample - 1; k >= 0; --k) {
      sum = static_cast<float>(static_cast<double>(sum) + window_squared_[r + k * hop_length_]);
    }
    interior[r] = sum;
  }
  for (int64_t s = lo; s < hi; ++s) {
    const int64_t n = s + n_fft_ / 2;  // index in the padded overlap-add buffer
    const int64_t t_first = n >= n_fft_ ? (n - n_fft_) / hop_length_ + 1 : 0;
    const int64_t t_last = std::min<int64_t>(num_frames - 1, n / hop_length_);
    float sum;
    if (t_last - t_first + 1 == per_sample && n_fft_ % hop_length_ == 0) {
      sum = interior[n % hop_length_];
    } else {
      sum = 0.0f;
      for (int64_t t = t_first; t <= t_last; ++t) {
        sum = static_cast<float>(static_cast<double>(sum) + window_squared_[n - t * hop_length_]);
      }
    }
    if (sum > FLT_MIN) out[s] /= sum;
  }
}

}  // namespace bailando::audio
