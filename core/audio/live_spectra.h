// The shared head of the live front end's chains: a live signal at a profile's rate, its STFT
// magnitude frames (the offline frames: centred, Hann, float32 magnitudes as numpy computes them)
// and their causal HPSS masks, one frame at a time as soon as the frame's window has arrived.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "core/audio/online_hpss.h"
#include "core/audio/online_signal.h"
#include "core/audio/stft.h"

namespace bailando::audio {

struct SpectralFrame {
  int64_t index = 0;
  std::vector<float> magnitude;        // (bins,) |STFT|
  std::vector<float> mask_harmonic;    // (bins,) soft masks
  std::vector<float> mask_percussive;  // (bins,)
};

class LiveSpectra {
 public:
  // past: samples before a frame's centre that later readers of signal() ask for (at least
  // n_fft / 2). harmonic_frames: the causal time median's length.
  LiveSpectra(int n_fft, int hop_length, int past, int harmonic_frames, int percussive_bins);

  void Append(absl::Span<const float> samples) { signal_.Append(samples); }
  void End() { signal_.End(); }
  // The next frame, when its window has arrived: fills *frame and returns true. The frame's
  // samples stay readable through signal() until the next call.
  bool Next(SpectralFrame* frame);
  const OnlineSignal& signal() const { return signal_; }
  int64_t frames_done() const { return next_; }

 private:
  const Stft stft_;
  OnlineSignal signal_;
  OnlineHpss hpss_;
  int64_t next_ = 0;
  std::vector<float> window_;
  std::vector<double> work_;
  std::vector<Complex> spectrum_;
};

}  // namespace bailando::audio
