// The music front end's facade (music_features.h) over the decoder, the resampler and the pipeline.
#include "core/audio/music_features.h"

#include "absl/strings/str_format.h"
#include "core/audio/feature_pipeline.h"
#include "core/common/status_macros.h"

namespace bailando {

double ProfileSampleRate(FeatureProfile profile) { return audio::ParamsFor(profile).sr; }

double ProfileFps(FeatureProfile profile) {
  const audio::ProfileParams p = audio::ParamsFor(profile);
  return p.sr / p.hop_length;
}

absl::StatusOr<MusicFeatures> ExtractFeatures(absl::Span<const float> signal, FeatureProfile profile,
                                              const AudioLimits& limits) {
  const double sr = ProfileSampleRate(profile);
  if (static_cast<double>(signal.size()) > limits.max_duration_seconds * sr) {
    return absl::InvalidArgumentError(absl::StrFormat("%.1f s of audio exceeds the %.1f s limit",
                                                      signal.size() / sr, limits.max_duration_seconds));
  }
  audio::PipelineOptions options;
  options.keep_intermediates = false;
  ASSIGN_OR_RETURN(audio::FeatureIntermediates r, audio::RunFeaturePipeline(signal, profile, options));
  MusicFeatures out;
  out.profile = profile;
  out.num_frames = r.num_frames;
  out.features = std::move(r.features);
  out.beat_frames = std::move(r.beats.beat_frames);
  out.bpm = r.beats.bpm;
  out.tuning = r.tuning;
  return out;
}

namespace {

// Takes the decoded audio by value so that it is freed before the DSP allocates its buffers.
absl::StatusOr<MusicFeatures> FromDecoded(DecodedAudio decoded, FeatureProfile profile,
                                          const AudioLimits& limits) {
  ASSIGN_OR_RETURN(std::vector<float> signal,
                   ResampleLikeEssentia(decoded.samples, decoded.sample_rate, ProfileSampleRate(profile)));
  std::vector<float>().swap(decoded.samples);
  return ExtractFeatures(signal, profile, limits);
}

}  // namespace

absl::StatusOr<MusicFeatures> ExtractFeaturesFromFile(const std::string& path, FeatureProfile profile,
                                                      const AudioLimits& limits) {
  ASSIGN_OR_RETURN(DecodedAudio decoded, DecodeAudioFile(path, limits));
  return FromDecoded(std::move(decoded), profile, limits);
}

absl::StatusOr<MusicFeatures> ExtractFeaturesFromBytes(absl::Span<const uint8_t> bytes, FeatureProfile profile,
                                                       const AudioLimits& limits) {
  ASSIGN_OR_RETURN(DecodedAudio decoded, DecodeAudioBytes(bytes, limits));
  return FromDecoded(std::move(decoded), profile, limits);
}

}  // namespace bailando
