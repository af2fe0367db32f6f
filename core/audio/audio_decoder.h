// Decoding with libsndfile (WAV PCM/float, FLAC, OGG/Vorbis, Opus, MP3, ...) into a mono float32
// signal at the file's own rate, the way essentia's AudioLoader + MonoMixer hand it to the
// resampler (docs/feature-spec.md section 2): mono as is, stereo (L + R) * 0.5 in float32, more
// channels (which essentia rejects) averaged. The public entry points are DecodeAudioFile /
// DecodeAudioBytes in music_features.h; the block-wise form here lets the resampler start before
// decoding ends.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/audio/music_features.h"

namespace bailando::audio {

// Sample rates outside this range are rejected as absurd. The bounds also keep every profile's
// resampling ratio inside libsamplerate's 1/256 .. 256.
inline constexpr double kMinInputSampleRate = 1000.0;
inline constexpr double kMaxInputSampleRate = 768000.0;
// More channels than this is not audio a user means to send.
inline constexpr int kMaxInputChannels = 64;

// Receives the decoded mono signal in blocks. An error returned by a callback stops decoding and is
// returned by the decode call.
class DecodeSink {
 public:
  virtual ~DecodeSink() = default;
  // Once, before any block. frames_hint: the header's frame count, or -1 when unknown.
  virtual absl::Status Begin(double sample_rate, int channels, int64_t frames_hint) = 0;
  // Consecutive blocks of finite samples (non-finite input is an error before it reaches here).
  virtual absl::Status Block(absl::Span<const float> mono) = 0;
};

// Validates the header (rate, channels, duration), decodes and downmixes, checks every sample and
// the limits while reading. InvalidArgument for bad input, NotFound for a missing file.
absl::Status DecodeAudioFileTo(const std::string& path, const AudioLimits& limits,
                               DecodeSink* sink);
absl::Status DecodeAudioBytesTo(absl::Span<const uint8_t> bytes, const AudioLimits& limits,
                                DecodeSink* sink);

}  // namespace bailando::audio
