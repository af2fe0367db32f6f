// `bailando features`: any audio file -> Bailando's (T, 438) music features as .npy, optionally
// dumping every intermediate under the reference data's file names (docs/music-frontend.md).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/audio/audio_loader.h"
#include "core/audio/cqt.h"
#include "core/audio/feature_pipeline.h"
#include "core/audio/live_features.h"
#include "core/audio/music_features.h"
#include "core/audio/resampler.h"
#include "core/common/constants.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"
#include "tools/bailando/command.h"

namespace bailando::cli {
namespace {

using audio::FeatureIntermediates;

struct Source {
  std::vector<float> signal;  // mono at the profile rate
  double source_rate = 0;
  int source_channels = 0;
  int64_t source_samples = 0;
  double src_ratio = 1.0;
};

// An audio file (decoded and resampled like essentia's MonoLoader), or a float32 .npy signal that
// is already at the profile's rate (e.g. a reference audio.npy).
absl::StatusOr<Source> LoadSource(const std::string& path, FeatureProfile profile,
                                  const AudioLimits& limits) {
  Source s;
  const double rate = ProfileSampleRate(profile);
  if (absl::EndsWith(path, ".npy")) {
    ASSIGN_OR_RETURN(NpyArray array, ReadNpy(path));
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
  ASSIGN_OR_RETURN(audio::LoadedAudio loaded, audio::LoadMonoFile(path, rate, limits));
  s.source_rate = loaded.source_rate;
  s.source_channels = loaded.source_channels;
  s.source_samples = loaded.source_frames;
  s.src_ratio = audio::EssentiaResampleRatio(loaded.source_rate, rate);
  s.signal = std::move(loaded.signal);
  return s;
}

absl::Status MakeDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return FileError(dir, "cannot create the folder", ec.value());
  return absl::OkStatus();
}

// Writes each intermediate as <dir>/<name>.npy plus meta.json (the names of
// docs/feature-spec.md section 13, as the reference data in tests/data uses them).
absl::Status WriteDump(const std::string& dir, const Source& source,
                       const FeatureIntermediates& r) {
  RETURN_IF_ERROR(MakeDirectory(dir));
  const int64_t T = r.num_frames, N = r.num_samples;
  const auto& p = r.params;
  auto put = [&](const std::string& name, const NpyArray& array) {
    return WriteNpy(absl::StrCat(dir, "/", name, ".npy"), array);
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
  RETURN_IF_ERROR(put("features", MakeNpy(absl::MakeConstSpan(r.features), {T, kMusicFeatureDim})));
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
      {"fmin_tuned_hz", audio::kNoteC1Hz * std::pow(2.0, r.tuning / p.bins_per_octave)},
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
  return WriteFileAtomically(dir + "/meta.json", meta.dump(1) + "\n");
}

class FeaturesCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("input", input_,
                   "audio file (WAV, FLAC, OGG/Vorbis, Opus, MP3, any rate, mono/stereo), or a "
                   "float32 .npy signal already at the profile's rate (3840 or 30720 Hz)")
        ->required();
    app.add_option("--fps", fps_,
                   "7.5 (3840 Hz, the GPT's conditioning) or 60 (30720 Hz, beats for rewards/BAS)")
        ->check(CLI::IsMember({"7.5", "60"}))
        ->capture_default_str();
    app.add_option("--out", out_, "output .npy: (T, 438) float64")->required();
    app.add_option("--dump", dump_dir_,
                   "also write every intermediate here, under the reference data's file names");
    app.add_option("--threads", threads_, "DSP threads (0: all cores, at most 8)")
        ->check(CLI::Range(0, 256))
        ->capture_default_str();
    app.add_option("--max-seconds", limits_.max_duration_seconds, "reject longer input")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app.add_flag("--online", online_,
                 "the live front end: exactly what a live (PCM) stream of the file computes, "
                 "frame by frame with a fixed delay (7.5 fps; docs/music-frontend.md, "
                 "\"Live input\")");
  }

  absl::Status Run() override {
    if (online_) return RunOnline();
    const FeatureProfile profile = fps_ == "60" ? FeatureProfile::k60Fps : FeatureProfile::k7_5Fps;
    const auto start = std::chrono::steady_clock::now();
    ASSIGN_OR_RETURN(const Source source, LoadSource(input_, profile, limits_));
    const double max_samples = limits_.max_duration_seconds * ProfileSampleRate(profile);
    if (static_cast<double>(source.signal.size()) > max_samples) {
      return absl::InvalidArgumentError(absl::StrCat(input_, ": longer than --max-seconds"));
    }
    audio::PipelineOptions options;
    options.num_threads = threads_;
    options.keep_intermediates = !dump_dir_.empty();
    ASSIGN_OR_RETURN(const FeatureIntermediates result,
                     audio::RunFeaturePipeline(source.signal, profile, options));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    RETURN_IF_ERROR(WriteNpy(out_, MakeNpy(absl::MakeConstSpan(result.features),
                                           {result.num_frames, kMusicFeatureDim})));
    if (!dump_dir_.empty()) RETURN_IF_ERROR(WriteDump(dump_dir_, source, result));
    std::cout << absl::StrFormat(
        "%s: %d frames at %s fps, tuning %.2f, bpm %.2f, %d beats (%.3f s) -> %s\n", input_,
        result.num_frames, fps_, result.tuning, result.beats.bpm, result.beats.beat_frames.size(),
        seconds, out_);
    return absl::OkStatus();
  }

 private:
  absl::Status RunOnline() {
    if (fps_ != "7.5" || !dump_dir_.empty() || absl::EndsWith(input_, ".npy")) {
      return absl::InvalidArgumentError(
          "--online takes an audio file and writes the 7.5 fps features only (no --fps 60, "
          "--dump or .npy signal)");
    }
    const auto start = std::chrono::steady_clock::now();
    ASSIGN_OR_RETURN(const MusicFeatures result, ExtractLiveFeaturesFromFile(input_, limits_));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    RETURN_IF_ERROR(WriteNpy(out_, MakeNpy(absl::MakeConstSpan(result.features),
                                           {result.num_frames, kMusicFeatureDim})));
    std::cout << absl::StrFormat(
        "%s: %d frames at 7.5 fps (online), music bpm %.2f, %d music beats (%.3f s) -> %s\n",
        input_, result.num_frames, result.music_beats.bpm, result.music_beats.seconds.size(),
        seconds, out_);
    return absl::OkStatus();
  }

  bool online_ = false;
  std::string input_, out_, dump_dir_;
  std::string fps_ = "7.5";
  int threads_ = 0;
  AudioLimits limits_;
};

BAILANDO_REGISTER_COMMAND(FeaturesCommand, "features",
                          "audio file -> Bailando's (T, 438) music features (.npy)");

}  // namespace
}  // namespace bailando::cli
