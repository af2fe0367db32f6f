// The CQT's 2:1 decimator: resampy 0.2.2 resample(x, 2, 1, filter='kaiser_fast') as librosa 0.8.1
// calls it (docs/feature-spec.md section 8.2). At ratio 1/2 resampy's interpolator reduces to a
// 63-tap FIR on the even input samples; its float32 accumulation order is reproduced, so the output
// matches resampy to the last bit for the same input. resampy >= 0.3 uses another table: not this
// one.
#pragma once

#include <array>
#include <vector>

#include "absl/types/span.h"

namespace bailando::audio {

class ResampyHalfband {
 public:
  ResampyHalfband();

  // y[t] = sum_{j=-31..31} g[|j|] x[2t + j] (samples outside x skipped), t < floor(len / 2),
  // accumulated in float32 over j = 0, -1, ..., -31, then 1, ..., 31. num_threads > 1 splits t.
  std::vector<float> Decimate(absl::Span<const float> x, int num_threads) const;

  // librosa.resample(x, 2, 1, res_type='kaiser_fast', scale=True): Decimate, zero-padded to
  // ceil(len / 2), divided by float32(sqrt(1/2)).
  std::vector<float> DownsampleScaled(absl::Span<const float> x, int num_threads) const;

  // g[j] = 0.5 * 0.85 sinc(0.85 j / 2) K(j / 16), K the right half of a Kaiser window (beta
  // 8.555504641634386) over 16 zero crossings: resampy's kaiser_fast table (precision 512, rolloff
  // 0.85) read every 256 entries, times the 1/2 ratio.
  const std::array<double, 32>& taps() const { return taps_; }

 private:
  std::array<double, 32> taps_;
};

}  // namespace bailando::audio
