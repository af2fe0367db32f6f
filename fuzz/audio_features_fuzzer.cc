// libFuzzer target for the music front end's byte entry point. The first byte picks the path:
// even -> ExtractFeaturesFromBytes (libsndfile decode, resample, DSP) at 7.5 fps, odd -> the same
// at 60 fps with a shorter duration cap; bit 1 set -> the remaining bytes are taken as raw float32
// samples for ExtractFeatures (the DSP on arbitrary floats: NaN, Inf, huge values, any length).
// Any Status is fine; crashes, sanitizer reports, timeouts and leaks are findings.
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/audio/music_features.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const uint8_t mode = data[0];
  const bailando::FeatureProfile profile =
      (mode & 1) ? bailando::FeatureProfile::k60Fps : bailando::FeatureProfile::k7_5Fps;
  bailando::AudioLimits limits;
  // Keep one execution well under a second under ASan: the DSP cost grows with the duration.
  limits.max_duration_seconds = (mode & 1) ? 1.0 : 8.0;
  limits.max_input_bytes = 1 << 20;
  const uint8_t* body = data + 1;
  const size_t body_size = size - 1;
  if (mode & 2) {
    std::vector<float> samples(body_size / sizeof(float));
    if (!samples.empty()) std::memcpy(samples.data(), body, samples.size() * sizeof(float));
    (void)bailando::ExtractFeatures(samples, profile, limits);
  } else {
    (void)bailando::ExtractFeaturesFromBytes(absl::MakeConstSpan(body, body_size), profile, limits);
  }
  return 0;
}
