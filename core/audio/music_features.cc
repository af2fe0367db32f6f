// The music front end's facade (music_features.h) over the decoder, the resampler and the pipeline.
#include "core/audio/music_features.h"

#include <thread>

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

namespace {

absl::StatusOr<MusicFeatures> ExtractWithOptions(absl::Span<const float> signal,
                                                 FeatureProfile profile, const AudioLimits& limits,
                                                 const ExtractOptions& extract);

}  // namespace

absl::StatusOr<MusicFeatures> ExtractFeatures(absl::Span<const float> signal,
                                              FeatureProfile profile, const AudioLimits& limits) {
  return ExtractWithOptions(signal, profile, limits, ExtractOptions{});
}

namespace {

absl::StatusOr<MusicFeatures> ExtractWithOptions(absl::Span<const float> signal,
                                                 FeatureProfile profile, const AudioLimits& limits,
                                                 const ExtractOptions& extract) {
  const double sr = ProfileSampleRate(profile);
  if (static_cast<double>(signal.size()) > limits.max_duration_seconds * sr) {
    return absl::InvalidArgumentError(absl::StrFormat("%.1f s of audio exceeds the %.1f s limit",
                                                      signal.size() / sr,
                                                      limits.max_duration_seconds));
  }
  audio::PipelineOptions options;
  options.keep_intermediates = false;
  options.keep_going = extract.keep_going;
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

MusicBeats BeatsOf(const std::vector<int64_t>& frames, double bpm, double fps) {
  MusicBeats beats;
  beats.tracked = true;
  beats.bpm = bpm;
  for (int64_t f : frames) beats.seconds.push_back(static_cast<double>(f) / fps);
  return beats;
}

// The features of `profile` from `signals` (one per requested rate: the profile's, then 30720 Hz
// when the 7.5 fps profile also tracks the music beats).
absl::StatusOr<MusicFeatures> FeaturesFromSignals(const std::vector<audio::LoadedAudio>& signals,
                                                  FeatureProfile profile, const AudioLimits& limits,
                                                  const ExtractOptions& options) {
  if (options.keep_going) RETURN_IF_ERROR(options.keep_going());  // after decoding
  if (!options.music_beats || profile == FeatureProfile::k60Fps) {
    ASSIGN_OR_RETURN(MusicFeatures out,
                     ExtractWithOptions(signals[0].signal, profile, limits, options));
    if (options.music_beats)
      out.music_beats = BeatsOf(out.beat_frames, out.bpm, ProfileFps(profile));
    return out;
  }
  // The beat tracking at 30720 Hz runs beside the 7.5 fps DSP (it costs about 1.7x as much), so
  // an idle machine adds little latency. Each pipeline's result does not depend on its threads.
  absl::StatusOr<audio::BeatTrack> beats = absl::UnknownError("beat tracking did not run");
  std::thread tracker(
      [&] { beats = audio::RunBeatPipeline(signals[1].signal, FeatureProfile::k60Fps); });
  absl::StatusOr<MusicFeatures> out =
      ExtractWithOptions(signals[0].signal, profile, limits, options);
  tracker.join();
  RETURN_IF_ERROR(out.status());
  RETURN_IF_ERROR(beats.status());
  out->music_beats = BeatsOf(beats->beat_frames, beats->bpm, ProfileFps(FeatureProfile::k60Fps));
  return out;
}

std::vector<double> RatesFor(FeatureProfile profile, const ExtractOptions& options) {
  std::vector<double> rates = {ProfileSampleRate(profile)};
  if (options.music_beats && profile != FeatureProfile::k60Fps) {
    rates.push_back(ProfileSampleRate(FeatureProfile::k60Fps));
  }
  return rates;
}

}  // namespace

absl::StatusOr<MusicFeatures> ExtractFeaturesFromFile(const std::string& path,
                                                      FeatureProfile profile,
                                                      const AudioLimits& limits,
                                                      const ExtractOptions& options) {
  ASSIGN_OR_RETURN(const std::vector<audio::LoadedAudio> signals,
                   audio::LoadMonoFileAtRates(path, RatesFor(profile, options), limits));
  return FeaturesFromSignals(signals, profile, limits, options);
}

absl::StatusOr<MusicFeatures> ExtractFeaturesFromBytes(absl::Span<const uint8_t> bytes,
                                                       FeatureProfile profile,
                                                       const AudioLimits& limits,
                                                       const ExtractOptions& options) {
  ASSIGN_OR_RETURN(const std::vector<audio::LoadedAudio> signals,
                   audio::LoadMonoBytesAtRates(bytes, RatesFor(profile, options), limits));
  return FeaturesFromSignals(signals, profile, limits, options);
}

}  // namespace bailando
