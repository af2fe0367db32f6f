// librosa.feature.delta(data, width=3): a Savitzky-Golay first derivative (window 3, polyorder 1,
// mode 'interp'), i.e. (x[t+1] - x[t-1]) / 2 inside and the neighbouring value at both ends
// (docs/feature-spec.md section 6).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace bailando::audio {

// data: (rows, T) row-major float32, T >= 3 -> (rows, T) float32.
std::vector<float> DeltaWidth3(absl::Span<const float> data, int rows, int64_t num_frames);

}  // namespace bailando::audio
