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
      column_(harmonic_frames),
      harmonic_(num_bins),
      percussive_(num_bins) {}

void OnlineHpss::Push(const float* magnitude, float* mask_harmonic, float* mask_percussive) {
  const int slot = static_cast<int>(frames_ % harmonic_frames_);
  std::copy(magnitude, magnitude + num_bins_, history_.begin() + slot * num_bins_);
  ++frames_;
  const int count = static_cast<int>(std::min<int64_t>(frames_, harmonic_frames_));
  // The median of the frames at hand (the upper middle of an even count, as nth_element picks).
  for (int k = 0; k < num_bins_; ++k) {
    for (int i = 0; i < count; ++i) column_[i] = history_[static_cast<size_t>(i) * num_bins_ + k];
    std::nth_element(column_.begin(), column_.begin() + count / 2, column_.begin() + count);
    harmonic_[k] = column_[count / 2];
  }
  MedianFilterRow(magnitude, num_bins_, percussive_bins_, percussive_.data());
  for (int k = 0; k < num_bins_; ++k) {
    SoftMasks(harmonic_[k], percussive_[k], &mask_harmonic[k], &mask_percussive[k]);
  }
}

}  // namespace bailando::audio
