// Frame-by-frame onset strength (see header; the offline form is onset.cc).
#include "core/audio/online_onset.h"

#include <algorithm>

#include "core/audio/onset.h"
#include "core/audio/power_to_db.h"

namespace bailando::audio {

OnlineOnset::OnlineOnset(double sr, int n_fft, int hop_length, int n_mels, int lag)
    : bank_(sr, n_fft, n_mels, 0.0, kOnsetMelFmax),
      lag_(lag),
      shift_(lag + n_fft / (2 * hop_length)),
      history_(static_cast<size_t>(lag + n_fft / (2 * hop_length) + 1) * n_mels),
      power_(n_fft / 2 + 1),
      current_(n_mels),
      previous_(n_mels),
      flux_(n_mels) {}

float OnlineOnset::Push(const float* magnitude) {
  const int n_mels = bank_.n_mels();
  const int slots = shift_ + 1;
  for (int k = 0; k < bank_.num_bins(); ++k) power_[k] = magnitude[k] * magnitude[k];
  float* mel = history_.data() + static_cast<size_t>(frames_ % slots) * n_mels;
  bank_.Apply(power_.data(), mel);
  max_power_ = std::max(max_power_, *std::max_element(mel, mel + n_mels));
  const int64_t t = frames_++;
  if (t < shift_) return 0.0f;
  // The flux of onset frame t compares mel frames t - shift + lag and t - shift, both in the ring.
  const int64_t cur = t - shift_ + lag_;
  const int64_t prev = t - shift_;
  std::copy_n(history_.data() + static_cast<size_t>(cur % slots) * n_mels, n_mels,
              current_.begin());
  std::copy_n(history_.data() + static_cast<size_t>(prev % slots) * n_mels, n_mels,
              previous_.begin());
  PowerToDbWithMaxInPlace(absl::MakeSpan(current_), DbReference::kOne, max_power_);
  PowerToDbWithMaxInPlace(absl::MakeSpan(previous_), DbReference::kOne, max_power_);
  for (int m = 0; m < n_mels; ++m) flux_[m] = std::max(0.0f, current_[m] - previous_[m]);
  return Float32Median(&flux_);
}

}  // namespace bailando::audio
