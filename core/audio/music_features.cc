// The music front end's facade (music_features.h) over the decoder, the resampler and the pipeline.
#include "core/audio/music_features.h"

#include "absl/strings/str_format.h"
#include "core/audio/audio_loader.h"
#include "core/audio/feature_pipeline.h"
#include "core/common/status_macros.h"

namespace bailando {

double ProfileSampleRate(FeatureProfile profile) { return audio::ParamsFor(profile).sr; }

double ProfileFps(FeatureProfile profile) {
  const audio::ProfileParams p = audio::ParamsFor(profile);
  return p.sr / p.hop_length;
}

absl::StatusOr<MusicFeatures> ExtractFeatures(absl::Span<const float> signal,
                                              FeatureProfile profile, const AudioLimits& limits) {
  const double sr = ProfileSampleRate(profile);
  if (static_cast<double>(signal.size()) > limits.max_duration_seconds * sr) {
    return absl::InvalidArgumentError(absl::StrFormat("%.1f s of audio exceeds the %.1f s limit",
                                                      signal.size() / sr,
                                                      limits.max_duration_seconds));
  }
  audio::PipelineOptions options;
  options.keep_intermediates = false;
  ASSIGN_OR_RETURN(audio::FeatureIntermediates r,
                   audio::RunFeaturePipeline(signal, profile, options));
  MusicFeatures out;
  out.profile = profile;
  out.num_frames = r.num_frames;
  out.features = std::move(r.features);
  out.beat_frames = std::move(r.beats.beat_frames);
  out.bpm = r.beats.bpm;
  out.tuning = r.tuning;
  return out;
}

absl::StatusOr<MusicFeatures> ExtractFeaturesFromFile(const std::string& path,
                                                      FeatureProfile profile,
                                                      const AudioLimits& limits) {
  ASSIGN_OR_RETURN(audio::LoadedAudio loaded,
                   audio::LoadMonoFile(path, ProfileSampleRate(profile), limits));
  return ExtractFeatures(loaded.signal, profile, limits);
}

absl::StatusOr<MusicFeatures> ExtractFeaturesFromBytes(absl::Span<const uint8_t> bytes,
                                                       FeatureProfile profile,
                                                       const AudioLimits& limits) {
  ASSIGN_OR_RETURN(audio::LoadedAudio loaded,
                   audio::LoadMonoBytes(bytes, ProfileSampleRate(profile), limits));
  return ExtractFeatures(loaded.signal, profile, limits);
}

}  // namespace bailando
