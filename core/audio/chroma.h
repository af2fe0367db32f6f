// chroma_cqt's folding of a CQT magnitude into 12 pitch classes with per-frame max normalisation
// (librosa.filters.cq_to_chroma + util.normalize(norm=inf), docs/feature-spec.md section 8.3).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace bailando::audio {

// cqt: (n_bins, T) float32 with the CQT's first bin on C (fmin = C1; the tuning shift does not move
// the folding). Bin b feeds class ((b + bins_per_octave/n_chroma/2) mod bins_per_octave) /
// (bins_per_octave / n_chroma), i.e. C gets bins {35, 0, 1} of each 36-bin octave. Each frame is
// divided by its maximum unless that is below FLT_MIN. Returns (n_chroma, T) float32.
std::vector<float> ChromaFromCqt(absl::Span<const float> cqt, int n_bins, int64_t num_frames,
                                 int bins_per_octave, int n_chroma);

}  // namespace bailando::audio
