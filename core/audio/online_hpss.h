// HPSS masks of a live STFT, frame by frame: librosa.decompose.hpss's soft masks (power 2) with
// the percussive median over frequency exactly as offline (31 bins, mirrored borders), and the
// harmonic median over time taken over past frames only (offline it is centred on the frame,
// 15 frames on each side, which a live stream would have to wait 2 s at 7.5 fps for).
#pragma once

#include <cstdint>
#include <vector>

namespace bailando::audio {

class OnlineHpss {
 public:
  // harmonic_frames: the time median's length, the current frame and those before it (odd).
  // percussive_bins: the frequency median's length (odd; librosa's kernel, 31).
  OnlineHpss(int num_bins, int harmonic_frames, int percussive_bins);
  int num_bins() const { return num_bins_; }
  // magnitude: |STFT| of the next frame (num_bins). Writes the soft masks of that frame
  // (num_bins each). Before harmonic_frames frames have arrived, the median is over those there.
  void Push(const float* magnitude, float* mask_harmonic, float* mask_percussive);

 private:
  const int num_bins_, harmonic_frames_, percussive_bins_;
  std::vector<float> history_;  // (harmonic_frames, num_bins) ring of past magnitudes
  // (num_bins, harmonic_frames): each bin's values of the frames at hand, kept sorted, so that a
  // new frame costs one removal and one insertion per bin instead of a selection.
  std::vector<float> sorted_;
  int64_t frames_ = 0;
  std::vector<float> harmonic_, percussive_;
};

}  // namespace bailando::audio
