// librosa 0.8.1's onset_strength(aggregate=np.median) of a live STFT, frame by frame: the same
// mel bands (fmax 11025 Hz, the quirk the 7.5 fps features depend on), float32 flux and median,
// and the same framing shift (onset frame t compares mel frames t - shift + lag and t - shift).
// The one difference: power_to_db's top_db floor comes from the largest power so far instead of
// the whole song's.
#pragma once

#include <cstdint>
#include <vector>

#include "core/audio/mel_filterbank.h"

namespace bailando::audio {

class OnlineOnset {
 public:
  // sr, n_fft, hop, n_mels, lag: the profile's (feature_pipeline.h ProfileParams).
  OnlineOnset(double sr, int n_fft, int hop_length, int n_mels, int lag);
  // magnitude: |STFT| of the percussive part of the next frame (n_fft / 2 + 1). Returns the onset
  // strength of the onset frame with the same index.
  float Push(const float* magnitude);

 private:
  const MelFilterbank bank_;
  const int lag_, shift_;
  std::vector<float> history_;  // (shift_ + 1, n_mels) ring of mel power frames
  int64_t frames_ = 0;
  float max_power_ = 0.0f;
  std::vector<float> power_, current_, previous_, flux_;
};

}  // namespace bailando::audio
