// The equivalent of essentia's MonoLoader(filename, sampleRate): decode, downmix and resample to
// the target rate. Decoding runs on the calling thread and resampling (the slower half) on a
// second one, overlapped through a bounded queue of decoded blocks, so the full-rate signal is
// never held in memory at once. The output is bit-identical to DecodeAudio* + ResampleLikeEssentia.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/audio/music_features.h"

namespace bailando::audio {

struct LoadedAudio {
  std::vector<float> signal;  // mono float32 at the requested rate
  double source_rate = 0;
  int source_channels = 0;
  int64_t source_frames = 0;
};

absl::StatusOr<LoadedAudio> LoadMonoFile(const std::string& path, double sample_rate,
                                         const AudioLimits& limits);
absl::StatusOr<LoadedAudio> LoadMonoBytes(absl::Span<const uint8_t> bytes, double sample_rate,
                                          const AudioLimits& limits);

// One decode, resampled to each rate (one resampling thread per rate); each signal is
// bit-identical to LoadMono*(…, rate, …).
absl::StatusOr<std::vector<LoadedAudio>> LoadMonoFileAtRates(const std::string& path,
                                                             absl::Span<const double> rates,
                                                             const AudioLimits& limits);
absl::StatusOr<std::vector<LoadedAudio>> LoadMonoBytesAtRates(absl::Span<const uint8_t> bytes,
                                                              absl::Span<const double> rates,
                                                              const AudioLimits& limits);

}  // namespace bailando::audio
