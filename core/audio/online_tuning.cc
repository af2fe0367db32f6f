// Trailing-window tuning estimate (see header).
#include "core/audio/online_tuning.h"

#include <algorithm>

namespace bailando::audio {

OnlineTuning::OnlineTuning(const TuningConfig& config) : config_(config) {
  window_.num_bins = config.n_fft / 2 + 1;
  window_.values.reserve(static_cast<size_t>(kWindowFrames) * window_.num_bins);
}

double OnlineTuning::Push(const float* magnitude) {
  const int bins = window_.num_bins;
  const int64_t slot = frames_ % kWindowFrames;
  if (window_.num_frames < kWindowFrames) {
    window_.values.insert(window_.values.end(), magnitude, magnitude + bins);
    ++window_.num_frames;
  } else {
    std::copy(magnitude, magnitude + bins, window_.frame(slot));
  }
  if (frames_++ % kUpdateFrames == 0) tuning_ = EstimateTuning(window_, config_, 1);
  return tuning_;
}

}  // namespace bailando::audio
