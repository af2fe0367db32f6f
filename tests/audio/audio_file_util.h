// Test helper: writes audio files with libsndfile (any container/codec it can encode) and reads
// files back as bytes, so decoder tests can build their inputs instead of shipping them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace bailando::audio::testing {

// interleaved: frames * channels floats in [-1, 1]. format: SF_FORMAT_* container | codec.
absl::Status WriteAudioFile(const std::string& path, const std::vector<float>& interleaved,
                            int channels, int sample_rate, int format);

// The file's bytes; fails the calling test (returning nothing) if it cannot be read.
std::vector<uint8_t> ReadBytes(const std::string& path);

}  // namespace bailando::audio::testing
