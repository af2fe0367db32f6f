// Shared helpers of the audio tests: fixture paths, .npy loading and error measurement.
#pragma once

#include <string>
#include <vector>

#include "absl/types/span.h"
#include "core/common/npy.h"
#include "gtest/gtest.h"

namespace bailando::audio::testing {

inline const std::vector<std::string>& FixtureClips() {
  static const std::vector<std::string> clips = {"synth120", "media_threat_60s_30s",
                                                 "clicks_sparse_3840"};
  return clips;
}

// ../shared/fixtures/features (7.5 fps) or features60 (60 fps).
inline std::string FixtureDir(bool sixty_fps, const std::string& clip) {
  return std::string(BAILANDO_FIXTURES_DIR) + (sixty_fps ? "/features60/" : "/features/") + clip;
}

inline std::string FixtureAudioPath(const std::string& clip) {
  const std::string base = std::string(BAILANDO_FIXTURES_DIR) + "/features/audio/" + clip;
  return clip == "clicks_sparse_3840" ? base + ".wav" : base + ".flac";
}

bool FixtureExists(const std::string& path);

// Reads <dir>/<name>.npy; fails the test (and returns an empty array) if it cannot.
NpyArray LoadFixture(const std::string& dir, const std::string& name);

// max |a - b| over all elements; +inf if the sizes differ.
double MaxAbsDiff(absl::Span<const double> a, absl::Span<const double> b);

template <typename T>
std::vector<double> ToDoubles(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}

}  // namespace bailando::audio::testing
