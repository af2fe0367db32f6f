// Tuning estimation, librosa.estimate_tuning(S=|STFT|, bins_per_octave) through piptrack and
// pitch_tuning (docs/feature-spec.md section 8.1). Every array librosa keeps in float32 is float32
// here, because the result is the argmax of a histogram whose top bins are often a few counts
// apart.
#pragma once

#include "core/audio/stft.h"

namespace bailando::audio {

struct TuningConfig {
  double sr = 3840.0;
  int n_fft = 2048;
  int bins_per_octave = 36;
  double resolution = 0.01;  // histogram bin width, in fractions of a bin
  double fmin = 150.0;       // piptrack's search band [fmin, min(fmax, sr/2))
  double fmax = 4000.0;
  float threshold = 0.1f;  // peaks must exceed threshold * (frame maximum)
};

// magnitude: |STFT| (T, n_fft/2 + 1) of the signal. Returns tau in [-0.5, 0.5): the left edge of
// the fullest histogram bin of the peak pitches' deviation from the bins_per_octave grid (first
// maximum on ties), or 0 when there are no peaks.
double EstimateTuning(const Spectrogram& magnitude, const TuningConfig& config, int num_threads);

}  // namespace bailando::audio
