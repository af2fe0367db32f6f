// A live signal at one rate, for the frame-by-frame stages of the live front end: it keeps only
// the samples later frames still read, and gives each frame's window with the offline STFT's
// padding (numpy 'reflect' at the start, and at the end once the input has ended), so that a
// frame whose window lies inside the signal sees exactly the offline samples.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace bailando::audio {

enum class WindowPadding {
  kReflect,  // the STFT's centre padding (librosa center=True, pad_mode='reflect')
  kZero,     // zeros outside the signal (the live CQT's long filters before the first sample)
};

class OnlineSignal {
 public:
  // Frames are centred on samples t * hop. `past` / `future`: the most samples before / from a
  // frame's centre that any reader asks for (the window of Window(t, before, after) must satisfy
  // before <= past, after <= future).
  OnlineSignal(int hop, int past, int future);

  void Append(absl::Span<const float> samples);
  void End();  // no more samples: the last frames' windows reflect at the end
  bool ended() const { return ended_; }
  int64_t size() const { return size_; }  // samples received

  // Whether frame t can be computed: its `future` samples have arrived (and, for frame 0's
  // reflection, one more), or the input ended and t < 1 + size / hop (the offline frame count).
  bool FrameReady(int64_t t) const;
  // Samples [t*hop - before, t*hop + after) into out (before + after values). Frame t must be
  // ready and at or after the oldest frame not yet released.
  void Window(int64_t t, int before, int after, WindowPadding padding, float* out) const;
  // Frames before t will not be asked for again: their samples may go.
  void Release(int64_t t);

 private:
  float Sample(int64_t i, WindowPadding padding) const;

  const int hop_, past_, future_;
  std::vector<float> kept_;  // samples [kept_begin_, size_)
  int64_t kept_begin_ = 0;
  int64_t size_ = 0;
  bool ended_ = false;
};

}  // namespace bailando::audio
