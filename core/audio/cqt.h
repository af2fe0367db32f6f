// Constant-Q transform magnitude, librosa 0.8.1 cqt() (= vqt with gamma 0) on the path Bailando's
// settings take: kaiser_fast resampling, no early downsampling, one 2:1 decimation per octave
// (docs/feature-spec.md section 8.2; 60 fps: section 14.1).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace bailando::audio {

inline constexpr double kNoteC1Hz = 32.70319566257483;  // librosa.note_to_hz('C1')

struct CqtConfig {
  double sr = 3840.0;
  int hop_length = 512;
  double fmin = kNoteC1Hz;
  int n_bins = 180;
  int bins_per_octave = 36;
  double tuning = 0.0;        // in fractions of a bin: fmin' = fmin 2^(tuning / bins_per_octave)
  double filter_scale = 1.0;  // norm=1 (L1 atoms), window='hann', scale=True, pad_mode='reflect'
  double sparsity = 0.01;     // quantile of each filter's L1 mass dropped
};

struct CqtMagnitude {
  int n_bins = 0;
  int64_t num_frames = 0;     // 1 + N / hop_length (octave 0's frames)
  std::vector<float> values;  // (n_bins, num_frames) row-major float32: |C|
};

// Fails (InvalidArgument) for settings that would need librosa's kaiser_best or early-downsampling
// branches, which Bailando's profiles never reach, or when the hop cannot be halved per octave.
absl::StatusOr<CqtMagnitude> ComputeCqtMagnitude(absl::Span<const float> y, const CqtConfig& config,
                                                 int num_threads);

}  // namespace bailando::audio
