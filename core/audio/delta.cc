// Width-3 delta (see header). The least-squares line through the first (last) three samples has the
// same slope as the centred difference at t = 1 (T - 2), hence the copied ends.
#include "core/audio/delta.h"

#include <cassert>

namespace bailando::audio {

std::vector<float> DeltaWidth3(absl::Span<const float> data, int rows, int64_t num_frames) {
  assert(num_frames >= 3);
  std::vector<float> out(static_cast<size_t>(rows) * num_frames);
  for (int r = 0; r < rows; ++r) {
    const float* x = data.data() + static_cast<size_t>(r) * num_frames;
    float* d = out.data() + static_cast<size_t>(r) * num_frames;
    for (int64_t t = 1; t + 1 < num_frames; ++t) {
      d[t] =
          static_cast<float>(0.5 * (static_cast<double>(x[t + 1]) - static_cast<double>(x[t - 1])));
    }
    d[0] = d[1];
    d[num_frames - 1] = d[num_frames - 2];
  }
  return out;
}

}  // namespace bailando::audio
