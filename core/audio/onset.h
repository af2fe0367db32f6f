// Onset strength, librosa.onset.onset_strength(y, sr, aggregate=np.median) in 0.8.1: spectral flux
// of a dB mel spectrogram whose filterbank tops out at the hard-coded fmax = 11025 Hz, median over
// the 128 bands, shifted by lag + n_fft / (2 hop) frames (docs/feature-spec.md section 9).
#pragma once

#include <vector>

#include "core/audio/mel_filterbank.h"
#include "core/audio/stft.h"

namespace bailando::audio {

inline constexpr double kOnsetMelFmax = 11025.0;  // librosa < 0.9's default; do not "fix" it

// np.median of float32 values: the middle value, or the float32 mean of the two middle values.
// Reorders *values.
float Float32Median(std::vector<float>* values);

struct OnsetStrength {
  std::vector<float> onset;   // (T,) float32
  std::vector<float> mel_db;  // (n_mels, T) float32: the dB mel spectrogram before the flux
};

// magnitude: |STFT| of the percussive signal (T, n_fft/2 + 1); bank: MelFilterbank(sr, n_fft, 128,
// 0, kOnsetMelFmax). onset[t] = 0 for t < lag + n_fft / (2 hop), else the median over bands of
// max(0, E[m, t'] - E[m, t' - lag]) with t' = t - n_fft / (2 hop). All in float32, as librosa, so
// that bands clipped to the dB floor give exactly zero flux.
OnsetStrength ComputeOnsetStrength(const Spectrogram& magnitude, const MelFilterbank& bank,
                                   int n_fft, int hop_length, int lag, int num_threads);

}  // namespace bailando::audio
