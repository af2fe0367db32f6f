// Tuning estimation on a live harmonic spectrogram: librosa's estimate_tuning (piptrack and the
// deviation histogram, tuning.h) over a trailing window of frames, re-estimated at a fixed
// cadence. Offline the whole song's harmonic spectrogram votes once; live, the last
// kWindowFrames frames vote every kUpdateFrames frames (and from the first frame on).
#pragma once

#include <cstdint>

#include "core/audio/stft.h"
#include "core/audio/tuning.h"

namespace bailando::audio {

class OnlineTuning {
 public:
  static constexpr int kWindowFrames = 225;  // 30 s at 7.5 fps
  static constexpr int kUpdateFrames = 8;    // about once a second at 7.5 fps

  explicit OnlineTuning(const TuningConfig& config);
  // magnitude: |STFT| of the harmonic part of the next frame (n_fft / 2 + 1). Returns the tuning
  // estimate to use from this frame on, in fractions of a bin.
  double Push(const float* magnitude);
  double tuning() const { return tuning_; }

 private:
  const TuningConfig config_;
  Spectrogram window_;  // (up to kWindowFrames, bins) ring; frame order does not change a histogram
  int64_t frames_ = 0;
  double tuning_ = 0;
};

}  // namespace bailando::audio
