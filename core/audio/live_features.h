// The music front end for live input: raw PCM in, Bailando's 438-d features (7.5 fps) out, each
// frame as soon as the audio it needs has arrived, with a fixed delay and memory bounded by the
// analysis windows (never by the stream's length). Plain types only, like music_features.h: the
// service and the tools include this header, never the online stages (core/audio/online_*.h).
// What differs from the offline front end, stage by stage: docs/music-frontend.md, "Live input".
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/audio/music_features.h"

namespace bailando {

enum class PcmEncoding {
  kS16Le,  // signed 16-bit little-endian, sample / 32768
  kF32Le,  // IEEE float32 little-endian, finite
};

// Raw interleaved PCM as a live client sends it.
struct PcmFormat {
  int sample_rate_hz = 48000;
  int channels = 2;
  PcmEncoding encoding = PcmEncoding::kS16Le;
  int bytes_per_sample() const { return encoding == PcmEncoding::kS16Le ? 2 : 4; }
  int bytes_per_frame() const { return bytes_per_sample() * channels; }
};

inline constexpr int kMinPcmSampleRateHz = 8000;
inline constexpr int kMaxPcmSampleRateHz = 192000;
inline constexpr int kMaxPcmChannels = 8;

// InvalidArgument naming the field in its message ("pcm.sample_rate_hz = 4000 is outside [8000,
// 192000]") and in its field payload (core/common/field_error.h: "pcm.sample_rate_hz"), or OK.
absl::Status ValidatePcmFormat(const PcmFormat& format);

struct LiveFeatureOptions {
  // Also track the music's beats online (the 60 fps profile's chain at 30720 Hz, causal): the
  // beats a live stream reports. About as costly again as the features themselves.
  bool music_beats = true;
};

// One live stream's front end. Not thread-safe: one caller at a time (a stream's reads are
// serial). The output depends on the samples alone: any split into pushes, any pacing, gives the
// same frames bit for bit.
class LiveFeatureExtractor {
 public:
  static absl::StatusOr<std::unique_ptr<LiveFeatureExtractor>> Create(
      const PcmFormat& format, const LiveFeatureOptions& options = {});
  virtual ~LiveFeatureExtractor() = default;

  // Raw interleaved bytes in `format`, any split (a push may end inside a sample: the remainder is
  // kept). Appends the feature frames that became complete to *frames ((n, 438) row-major
  // float32). InvalidArgument for a non-finite f32 sample (naming its index and time); after an
  // error the extractor must not be used again.
  virtual absl::Status PushBytes(absl::Span<const uint8_t> bytes, std::vector<float>* frames) = 0;
  // The same for samples already decoded to float (interleaved, `format.channels` per frame).
  virtual absl::Status PushSamples(absl::Span<const float> interleaved,
                                   std::vector<float>* frames) = 0;
  // The input ended: appends the remaining frames (those whose windows reach past the last
  // sample, computed with the offline front end's end padding), and commits the last beats.
  // FailedPrecondition when fewer than kMinSignalSamples samples (at 3840 Hz) ever arrived.
  virtual absl::Status Finish(std::vector<float>* frames) = 0;

  virtual int64_t frames_emitted() const = 0;    // 7.5 fps feature frames so far
  virtual int64_t samples_received() const = 0;  // per channel, at the input rate
  // Bytes of an incomplete sample frame kept from the last push (< bytes_per_frame).
  virtual size_t pending_bytes() const = 0;
  // The music beats committed since the last call, in seconds from the first sample.
  virtual std::vector<double> TakeNewBeats() = 0;
  virtual const std::vector<double>& beats() const = 0;  // every committed beat so far
  virtual double bpm() const = 0;  // the online tempo estimate (0 before any onset)
  // The fixed delay of a feature frame: frame t (music time t / 7.5 s) is emitted at the latest
  // once the samples up to t / 7.5 + this many seconds have been pushed.
  virtual double feature_delay_seconds() const = 0;
};

// LiveFeatureExtractor's delay for input at `sample_rate_hz` (what the stream header reports).
double LiveFeatureDelaySeconds(int sample_rate_hz);

// What a live stream of the file computes: decodes it (libsndfile, downmixed to mono at its own
// rate, as DecodeAudioFile) and pushes the samples through a LiveFeatureExtractor as mono f32.
// `music_beats` on the result holds the online beats (tracked = options.music_beats).
absl::StatusOr<MusicFeatures> ExtractLiveFeaturesFromFile(const std::string& path,
                                                          const AudioLimits& limits = {},
                                                          const LiveFeatureOptions& options = {});

}  // namespace bailando
