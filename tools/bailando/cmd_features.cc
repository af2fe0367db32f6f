// `bailando features`: any audio file -> Bailando's (T, 438) music features as .npy, optionally
// dumping every intermediate under the reference fixtures' file names (docs/music-frontend.md).
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/audio/audio_loader.h"
#include "core/audio/cqt.h"
#include "core/audio/feature_pipeline.h"
#include "core/audio/music_features.h"
#include "core/audio/resampler.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"
#include "tools/bailando/args.h"
#include "tools/bailando/command.h"

namespace {

using bailando::FeatureProfile;
using bailando::MakeNpy;
using bailando::audio::FeatureIntermediates;

int ExitCodeFor(const absl::Status& status) {
  return absl::IsInvalidArgument(status) || absl::IsNotFound(status) ? bailando::cli::kExitBadInput
                                                                     : bailando::cli::kExitFailure;
}

struct Source {
  std::vector<float> signal;  // mono at the profile rate
  double source_rate = 0;
  int source_channels = 0;
  int64_t source_samples = 0;
  double src_ratio = 1.0;
};

// An audio file (decoded and resampled like essentia's MonoLoader), or a float32 .npy signal that
// is already at the profile's rate (e.g. a fixture's audio.npy).
absl::StatusOr<Source> LoadSource(const std::string& path, FeatureProfile profile,
                                  const bailando::AudioLimits& limits) {
  Source s;
  const double rate = bailando::ProfileSampleRate(profile);
  if (absl::EndsWith(path, ".npy")) {
    ASSIGN_OR_RETURN(bailando::NpyArray array, bailando::ReadNpy(path));
    if (array.shape.size() != 1) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": a signal .npy must be 1-D, got shape ", array.ShapeString()));
    }
    s.signal = array.ToFloat();
    s.source_rate = rate;
    s.source_channels = 1;
    s.source_samples = static_cast<int64_t>(s.signal.size());
    return s;
  }
  ASSIGN_OR_RETURN(bailando::audio::LoadedAudio loaded,
                   bailando::audio::LoadMonoFile(path, rate, limits));
  s.source_rate = loaded.source_rate;
  s.source_channels = loaded.source_channels;
  s.source_samples = loaded.source_frames;
  s.src_ratio = bailando::audio::EssentiaResampleRatio(loaded.source_rate, rate);
  s.signal = std::move(loaded.signal);
  return s;
}

absl::Status MakeDirectory(const std::string& dir) {
  if (mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    return absl::InternalError(absl::StrCat("cannot create ", dir, ": ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

// Writes each intermediate as <dir>/<fixture name>.npy plus meta.json (spec section 13 names).
absl::Status WriteDump(const std::string& dir, const Source& source,
                       const FeatureIntermediates& r) {
  RETURN_IF_ERROR(MakeDirectory(dir));
  const int64_t T = r.num_frames, N = r.num_samples;
  const auto& p = r.params;
  auto put = [&](const std::string& name, const bailando::NpyArray& array) {
    return bailando::WriteNpy(absl::StrCat(dir, "/", name, ".npy"), array);
  };
  RETURN_IF_ERROR(put("audio", MakeNpy(absl::MakeConstSpan(source.signal), {N})));
  RETURN_IF_ERROR(put("melspe_db", MakeNpy(absl::MakeConstSpan(r.melspe_db), {p.n_mels, T})));
  RETURN_IF_ERROR(put("mfcc", MakeNpy(absl::MakeConstSpan(r.mfcc), {p.n_mfcc, T})));
  RETURN_IF_ERROR(put("mfcc_delta", MakeNpy(absl::MakeConstSpan(r.mfcc_delta), {p.n_mfcc, T})));
  RETURN_IF_ERROR(put("harmonic", MakeNpy(absl::MakeConstSpan(r.harmonic), {N})));
  RETURN_IF_ERROR(put("percussive", MakeNpy(absl::MakeConstSpan(r.percussive), {N})));
  RETURN_IF_ERROR(put("cqt_mag", MakeNpy(absl::MakeConstSpan(r.cqt_mag), {r.cqt_n_bins, T})));
  RETURN_IF_ERROR(put("chroma_cqt", MakeNpy(absl::MakeConstSpan(r.chroma_cqt), {p.n_chroma, T})));
  RETURN_IF_ERROR(
      put("onset_melspec_db", MakeNpy(absl::MakeConstSpan(r.onset_melspec_db), {p.n_mels, T})));
  RETURN_IF_ERROR(put("onset_env", MakeNpy(absl::MakeConstSpan(r.onset_env), {T})));
  RETURN_IF_ERROR(
      put("tempogram", MakeNpy(absl::MakeConstSpan(r.tempogram), {p.tempogram_win, T})));
  RETURN_IF_ERROR(put("beats_onehot", MakeNpy(absl::MakeConstSpan(r.beats_onehot), {T})));
  RETURN_IF_ERROR(put("beat_frames", MakeNpy(absl::MakeConstSpan(r.beats.beat_frames),
                                             {static_cast<int64_t>(r.beats.beat_frames.size())})));
  RETURN_IF_ERROR(
      put("features", MakeNpy(absl::MakeConstSpan(r.features), {T, bailando::kFeatureDim})));
  const auto& acf = r.beats.mean_autocorrelation;
  if (!acf.empty()) {
    RETURN_IF_ERROR(put("tempo_acf_mean",
                        MakeNpy(absl::MakeConstSpan(acf), {static_cast<int64_t>(acf.size())})));
  }
  if (!r.beats.local_score.empty()) {  // the beat DP ran (non-zero onsets)
    RETURN_IF_ERROR(put("beat_localscore", MakeNpy(absl::MakeConstSpan(r.beats.local_score), {T})));
    RETURN_IF_ERROR(
        put("beat_cumscore", MakeNpy(absl::MakeConstSpan(r.beats.cumulative_score), {T})));
    RETURN_IF_ERROR(put("beat_backlink", MakeNpy(absl::MakeConstSpan(r.beats.backlink), {T})));
  }
  int64_t onset_nonzero = 0;
  for (float v : r.onset_env) onset_nonzero += v != 0.0f;
  nlohmann::json meta = {
      {"tuning_bins36", r.tuning},
      {"fmin_tuned_hz", bailando::audio::kNoteC1Hz * std::pow(2.0, r.tuning / p.bins_per_octave)},
      {"bpm", r.beats.bpm},
      {"beat_frames", r.beats.beat_frames},
      {"onset_env_nonzero_frames", onset_nonzero},
      {"source_sr", source.source_rate},
      {"source_channels", source.source_channels},
      {"source_samples", source.source_samples},
      {"src_ratio", source.src_ratio},
      {"resampler",
       "libsamplerate SRC_SINC_MEDIUM_QUALITY, essentia-style 4096 chunks (bailando_audio)"},
      {"sr", p.sr},
      {"N", N},
      {"T", T},
      {"n_octaves", p.n_octaves},
      {"cqt_n_bins", r.cqt_n_bins},
  };
  if (r.beats.period > 0) {
    meta["beat_period_frames"] = r.beats.period;
    meta["last_beat_before_trim"] = r.beats.last_beat_before_trim;
  }
  std::ofstream out(dir + "/meta.json");
  out << meta.dump(1) << "\n";
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", dir, "/meta.json"));
  return absl::OkStatus();
}

}  // namespace

BAILANDO_COMMAND(features, "features", "audio file -> Bailando's (T, 438) music features (.npy)") {
  namespace cli = bailando::cli;
  cli::ArgParser parser("features", "IN [--fps 7.5|60] --out feats.npy [--dump DIR]");
  parser.AddPositional("IN",
                       "audio file (WAV, FLAC, OGG/Vorbis, Opus, MP3, any rate, mono/stereo), or a "
                       "float32 .npy signal already at the profile's rate (3840 or 30720 Hz)");
  parser.AddFlag("fps",
                 "7.5 (3840 Hz, the GPT's conditioning) or 60 (30720 Hz, beats for rewards/BAS)",
                 "7.5");
  parser.AddFlag("out", "output .npy: (T, 438) float64");
  parser.AddFlag("dump",
                 "also write every intermediate here, under the reference fixtures' file names");
  parser.AddFlag("threads", "DSP threads (0: all cores, at most 8)", "0");
  parser.AddFlag("max-seconds", "reject longer input", "600");
  if (int code = cli::ParseOrExit(parser, args); code >= 0) return code;

  auto fail = [](const absl::Status& status, int code) {
    std::cerr << "features: " << status.message() << "\n";
    return code;
  };
  auto in = parser.String("IN");
  auto out = parser.String("out");
  auto fps = parser.String("fps");
  auto threads = parser.Int("threads");
  auto max_seconds = parser.Double("max-seconds");
  for (const absl::Status& s :
       {in.status(), out.status(), fps.status(), threads.status(), max_seconds.status()}) {
    if (!s.ok()) return fail(s, cli::kExitBadInput);
  }
  FeatureProfile profile;
  if (*fps == "7.5") {
    profile = FeatureProfile::k7_5Fps;
  } else if (*fps == "60") {
    profile = FeatureProfile::k60Fps;
  } else {
    return fail(
        absl::InvalidArgumentError(absl::StrCat("--fps must be 7.5 or 60, got '", *fps, "'")),
        cli::kExitBadInput);
  }
  if (*threads < 0 || *threads > 256) {
    return fail(absl::InvalidArgumentError("--threads must be in 0..256"), cli::kExitBadInput);
  }
  if (!(*max_seconds > 0))
    return fail(absl::InvalidArgumentError("--max-seconds must be > 0"), cli::kExitBadInput);
  bailando::AudioLimits limits;
  limits.max_duration_seconds = *max_seconds;

  const auto start = std::chrono::steady_clock::now();
  auto source = LoadSource(*in, profile, limits);
  if (!source.ok()) return fail(source.status(), ExitCodeFor(source.status()));
  const double max_samples = limits.max_duration_seconds * bailando::ProfileSampleRate(profile);
  if (static_cast<double>(source->signal.size()) > max_samples) {
    return fail(absl::InvalidArgumentError("input exceeds --max-seconds"), cli::kExitBadInput);
  }
  bailando::audio::PipelineOptions options;
  options.num_threads = static_cast<int>(*threads);
  options.keep_intermediates = parser.Has("dump");
  auto result = bailando::audio::RunFeaturePipeline(source->signal, profile, options);
  if (!result.ok()) return fail(result.status(), ExitCodeFor(result.status()));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  absl::Status st = bailando::WriteNpy(*out, MakeNpy(absl::MakeConstSpan(result->features),
                                                     {result->num_frames, bailando::kFeatureDim}));
  if (!st.ok()) return fail(st, cli::kExitFailure);
  if (parser.Has("dump")) {
    auto dir = parser.String("dump");
    if (st = WriteDump(*dir, *source, *result); !st.ok()) return fail(st, cli::kExitFailure);
  }
  std::cout << absl::StrFormat(
      "%s: %d frames at %s fps, tuning %.2f, bpm %.2f, %d beats (%.3f s) -> %s\n", *in,
      result->num_frames, *fps, result->tuning, result->beats.bpm, result->beats.beat_frames.size(),
      seconds, *out);
  return cli::kExitOk;
}
