// Harmonic/percussive source separation, librosa.effects.hpss(y) with its defaults (kernel 31,
// power 2, margin 1: soft masks with split zeros), docs/feature-spec.md section 7.
#pragma once

#include <algorithm>
#include <cfloat>
#include <vector>

#include "absl/types/span.h"
#include "core/audio/stft.h"

namespace bailando::audio {

// librosa.util.softmask(X, X_ref, power=2, split_zeros=True) in float32:
// (X/Z)^2 / ((X/Z)^2 + (X_ref/Z)^2) with Z = max(X, X_ref), and 0.5 where Z < FLT_MIN.
// h: the harmonic (time-median) magnitude, p: the percussive (frequency-median) one.
inline void SoftMasks(float h, float p, float* mask_h, float* mask_p) {
  const float z = std::max(h, p);
  if (z < FLT_MIN) {
    *mask_h = *mask_p = 0.5f;
    return;
  }
  float a = h / z, b = p / z;
  a *= a;
  b *= b;
  *mask_h = a / (a + b);
  *mask_p = b / (b + a);
}

struct HpssResult {
  std::vector<float> harmonic;    // (N,) float32
  std::vector<float> percussive;  // (N,) float32
};

// y: (N,) signal; magnitude: MagnitudeSpectrogram(y, stft) with stft the Hann n_fft/hop analysis.
// H = median over kernel_size frames per bin, P = median over kernel_size bins per frame; masks
// H^2/(H^2+P^2) and P^2/(H^2+P^2) (0.5 each where max(H, P) < FLT_MIN) scale the complex STFT, and
// each part is inverted with istft and zero-padded to N. Samples n >= hop * floor(N / hop) are 0.
HpssResult Hpss(absl::Span<const float> y, const Spectrogram& magnitude, const Stft& stft,
                int kernel_size, int num_threads);

}  // namespace bailando::audio
