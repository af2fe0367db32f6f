// MFCCs from a dB mel spectrogram: librosa.feature.mfcc(S=...) = scipy's orthonormal DCT-II over
// the mel axis, first n_mfcc coefficients, no lifter (docs/feature-spec.md section 5).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace bailando::audio {

// The orthonormal DCT-II rows: (n_mfcc, n_mels) float64.
std::vector<double> MfccBasis(int n_mels, int n_mfcc);

// One frame (the live front end): mel_db (n_mels,) -> out (n_mfcc,), the same sums as Mfcc's.
void MfccFrame(const float* mel_db, const std::vector<double>& basis, int n_mels, int n_mfcc,
               float* out);

// mel_db: (n_mels, T) row-major float32 -> (n_mfcc, T) float32, accumulated in double.
std::vector<float> Mfcc(absl::Span<const float> mel_db, int n_mels, int64_t num_frames, int n_mfcc);

}  // namespace bailando::audio
