// A stereo mix bus in float32 at one sample rate, which the synthesiser's voices add into.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace bailando::corpus {

struct StereoBuffer {
  StereoBuffer(int rate, int64_t frames)
      : sample_rate(rate), left(frames, 0.0f), right(frames, 0.0f) {}

  int64_t frames() const { return static_cast<int64_t>(left.size()); }
  int64_t FrameAt(double seconds) const {
    return static_cast<int64_t>(std::llround(seconds * sample_rate));
  }

  // Adds a mono sample with an equal-power pan (-1 hard left .. +1 hard right); ignores frames
  // outside the buffer, so voices may ring past the end of the clip.
  void AddPanned(int64_t frame, float value, float left_gain, float right_gain) {
    if (frame < 0 || frame >= frames()) return;
    left[frame] += value * left_gain;
    right[frame] += value * right_gain;
  }
  static void PanGains(double pan, float* left_gain, float* right_gain) {
    const double angle = (pan + 1.0) * (M_PI / 4.0);
    *left_gain = static_cast<float>(std::cos(angle));
    *right_gain = static_cast<float>(std::sin(angle));
  }

  int sample_rate;
  std::vector<float> left;
  std::vector<float> right;
};

}  // namespace bailando::corpus
