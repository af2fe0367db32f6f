// The music front end's facade: any audio file (path or bytes) -> Bailando's 438-d features.
// Plain types only; service/ and tools/ include this header, never the DSP internals.
// Spec: docs/feature-spec.md (essentia MonoLoader + librosa 0.8.1, Bailando's extractor).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/constants.h"

namespace bailando {

// The two profiles Bailando's preprocessing used (docs/feature-spec.md sections 1-12 and 14).
enum class FeatureProfile {
  k7_5Fps,  // sr 3840 Hz, hop 512: the GPT's conditioning
  k60Fps,   // sr 30720 Hz, hop 512: the beat column read by the actor-critic reward and the BAS
};
double ProfileSampleRate(FeatureProfile profile);  // 3840 or 30720
double ProfileFps(FeatureProfile profile);         // 7.5 or 60

struct AudioLimits {
  double max_duration_seconds = 600.0;  // longer input is rejected, not truncated
  int64_t max_input_bytes = 256 << 20;
  // Decoding cost: samples before the downmix (rate x channels x seconds). Compressed silence is
  // tiny, so the byte limit does not bound it; checked from the header before decoding when the
  // file states its length, and while decoding otherwise. Default: 600 s of 48 kHz stereo.
  int64_t max_decoded_samples = kDefaultMaxDecodedSamples;
  static constexpr int64_t kDefaultMaxDecodedSamples = int64_t{600} * 48000 * 2;
};

// Decoded audio: mono float32 in [-1, 1] (stereo (L+R)/2; more channels averaged), at its own rate.
struct DecodedAudio {
  std::vector<float> samples;
  double sample_rate = 0;
  int channels = 0;  // channels in the source, before the downmix
};

// libsndfile decode from a file or from memory (WAV PCM/float, FLAC, OGG/Vorbis, Opus, MP3).
absl::StatusOr<DecodedAudio> DecodeAudioFile(const std::string& path,
                                             const AudioLimits& limits = {});
absl::StatusOr<DecodedAudio> DecodeAudioBytes(absl::Span<const uint8_t> bytes,
                                              const AudioLimits& limits = {});

// Resamples exactly as essentia's MonoLoader does (libsamplerate SRC_SINC_MEDIUM_QUALITY, float32
// ratio, 4096-sample chunks, its missing flush). Equal rates copy the signal.
absl::StatusOr<std::vector<float>> ResampleLikeEssentia(absl::Span<const float> samples,
                                                        double input_rate, double output_rate);

// The music's beats as a listener hears them: librosa's beat tracker run as the 60 fps profile
// runs it (30720 Hz, hop 512, docs/feature-spec.md section 11), where onsets exist. The 7.5 fps
// profile cannot tell: at 3840 Hz its onset envelope, and so its beat column and bpm, are zero
// (the librosa 0.8.1 quirk the trained weights depend on, docs/music-frontend.md).
struct MusicBeats {
  bool tracked = false;         // false: not requested
  std::vector<double> seconds;  // beat times from the start of the audio
  double bpm = 0;               // 0 when no onset was found
};

struct MusicFeatures {
  FeatureProfile profile = FeatureProfile::k7_5Fps;
  int64_t num_frames = 0;            // T = 1 + floor(N / 512)
  std::vector<double> features;      // (T, 438) row-major, float64 as Bailando stores them
  std::vector<int64_t> beat_frames;  // frames where column 53 is 1
  double bpm = 0;                    // the profile's own tempo; 0 when librosa found no onsets
  double tuning = 0;                 // estimated tuning, in fractions of a 36-per-octave bin
  MusicBeats music_beats;            // with ExtractOptions::music_beats
};

struct ExtractOptions {
  // Also track the music's beats (MusicBeats). For the 60 fps profile they are its own beats; for
  // the 7.5 fps profile the decoded audio is also resampled to 30720 Hz and the beat part of the
  // 60 fps pipeline runs on it (about a third of that profile's cost). The features do not change.
  bool music_beats = false;
  // Asked after decoding and between the DSP stages (PipelineOptions::keep_going): a status other
  // than OK stops the extraction and is returned. The service stops the work of a cancelled call,
  // or one whose deadline passed, there. Null: never asked.
  std::function<absl::Status()> keep_going;
};

// The DSP on a mono signal already at ProfileSampleRate(profile). Rejects (InvalidArgument) fewer
// than 1024 samples (T >= 3 frames, what librosa's delta needs), non-finite or absurd (|x| > 1024)
// samples, and more than limits.max_duration_seconds of signal.
absl::StatusOr<MusicFeatures> ExtractFeatures(absl::Span<const float> signal,
                                              FeatureProfile profile,
                                              const AudioLimits& limits = {});

// Decode + resample + DSP, the whole front end. Decoding overlaps resampling on a second thread;
// the DSP uses up to hardware-concurrency threads (at most 8). Safe to call concurrently.
absl::StatusOr<MusicFeatures> ExtractFeaturesFromFile(const std::string& path,
                                                      FeatureProfile profile,
                                                      const AudioLimits& limits = {},
                                                      const ExtractOptions& options = {});
absl::StatusOr<MusicFeatures> ExtractFeaturesFromBytes(absl::Span<const uint8_t> bytes,
                                                       FeatureProfile profile,
                                                       const AudioLimits& limits = {},
                                                       const ExtractOptions& options = {});

}  // namespace bailando
