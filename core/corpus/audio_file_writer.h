// Writes interleaved float audio to WAV or FLAC with libsndfile, in a few encodings so that the
// front end's decoder paths (PCM16, PCM24, float; WAV and FLAC) all see use.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/types/span.h"

namespace bailando::corpus {

enum class AudioEncoding {
  kFlac16,    // FLAC, 16-bit
  kFlac24,    // FLAC, 24-bit
  kWavPcm16,  // WAV, 16-bit PCM
  kWavFloat,  // WAV, 32-bit IEEE float
};
const char* AudioEncodingName(AudioEncoding encoding);  // "flac16", "flac24", "wav16", "wavf32"
const char* AudioEncodingExtension(AudioEncoding encoding);  // "flac" or "wav"

// samples: (frames, channels) interleaved, in [-1, 1]. Integer encodings are written without dither
// (libsndfile rounds), so the bytes are a pure function of the samples.
absl::Status WriteAudioFile(const std::string& path, absl::Span<const float> samples, int channels,
                            int sample_rate, AudioEncoding encoding);

}  // namespace bailando::corpus
