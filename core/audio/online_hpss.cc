// Causal HPSS masks (see header).
#include "core/audio/online_hpss.h"

#include <algorithm>

#include "core/audio/hpss.h"
#include "core/audio/median_filter.h"

namespace bailando::audio {

OnlineHpss::OnlineHpss(int num_bins, int harmonic_frames, int percussive_bins)
    : num_bins_(num_bins),
      harmonic_frames_(harmonic_frames),
      percussive_bins_(percussive_bins),
      history_(static_cast<size_t>(harmonic_frames) * num_bins),
      sorted_(static_cast<size_t>(harmonic_frames) * num_bins),
      harmonic_(num_bins),
      percussive_(num_bins) {}

void OnlineHpss::Push(const float* magnitude, float* mask_harmonic, float* mask_percussive) {
  const int slot = static_cast<int>(frames_ % harmonic_frames_);
  const int before = static_cast<int>(std::min<int64_t>(frames_, harmonic_frames_));
  float* oldest = history_.data() + static_cast<size_t>(slot) * num_bins_;
  for (int k = 0; k < num_bins_; ++k) {
    float* sorted = sorted_.data() + static_cast<size_t>(k) * harmonic_frames_;
    int count = before;
    if (count == harmonic_frames_) {  // the oldest frame leaves the window
      float* out = std::lower_bound(sorted, sorted + count, oldest[k]);
      std::copy(out + 1, sorted + count, out);
      --count;
    }
    float* in = std::upper_bound(sorted, sorted + count, magnitude[k]);
    std::copy_backward(in, sorted + count, sorted + count + 1);
    *in = magnitude[k];
    ++count;
    // The median of the frames at hand (the upper middle of an even count).
    harmonic_[k] = sorted[count / 2];
  }
  std::copy(magnitude, magnitude + num_bins_, oldest);
  ++frames_;
  MedianFilterRow(magnitude, num_bins_, percussive_bins_, percussive_.data());
  for (int k = 0; k < num_bins_; ++k) {
    SoftMasks(harmonic_[k], percussive_[k], &mask_harmonic[k], &mask_percussive[k]);
  }
}

}  // namespace bailando::audio
