// Chroma folding (see header). Sums run in double; librosa's float32 matrix product differs by
// float32 rounding only.
#include "core/audio/chroma.h"

#include <algorithm>
#include <cfloat>

namespace bailando::audio {

std::vector<float> ChromaFromCqt(absl::Span<const float> cqt, int n_bins, int64_t num_frames,
                                 int bins_per_octave, int n_chroma) {
  const int merge = bins_per_octave / n_chroma;  // CQT bins per pitch class
  std::vector<double> sums(static_cast<size_t>(n_chroma) * num_frames, 0.0);
  for (int b = 0; b < n_bins; ++b) {
    // cq_to_chroma: identity repeated `merge` times, rolled left by merge / 2, tiled per octave.
    const int cls = ((b % bins_per_octave + merge / 2) % bins_per_octave) / merge;
    const float* row = cqt.data() + static_cast<size_t>(b) * num_frames;
    double* acc = sums.data() + static_cast<size_t>(cls) * num_frames;
    for (int64_t t = 0; t < num_frames; ++t) acc[t] += row[t];
  }
  std::vector<float> chroma(sums.size());
  for (size_t i = 0; i < sums.size(); ++i) chroma[i] = static_cast<float>(sums[i]);
  for (int64_t t = 0; t < num_frames; ++t) {
    float peak = 0.0f;
    for (int c = 0; c < n_chroma; ++c) peak = std::max(peak, chroma[c * num_frames + t]);
    if (peak < FLT_MIN) continue;  // normalize(fill=None) leaves such frames as they are
    for (int c = 0; c < n_chroma; ++c) chroma[c * num_frames + t] /= peak;
  }
  return chroma;
}

}  // namespace bailando::audio
