// Harmonic/percussive source separation, librosa.effects.hpss(y) with its defaults (kernel 31,
// power 2, margin 1: soft masks with split zeros), docs/feature-spec.md section 7.
#pragma once

#include <vector>

#include "absl/types/span.h"
#include "core/audio/stft.h"

namespace bailando::audio {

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
