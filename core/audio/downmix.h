// The mono downmix every audio input goes through (files, and live PCM): one interleaved frame of
// `channels` samples -> one sample. Stereo is (L + R) / 2 in float32 as essentia's MonoLoader
// computes it; more channels are averaged in double.
#pragma once

namespace bailando::audio {

inline float DownmixFrame(const float* frame, int channels) {
  if (channels == 1) return frame[0];
  if (channels == 2) return (frame[0] + frame[1]) * 0.5f;
  double sum = 0.0;
  for (int c = 0; c < channels; ++c) sum += frame[c];
  return static_cast<float>(sum / channels);
}

}  // namespace bailando::audio
