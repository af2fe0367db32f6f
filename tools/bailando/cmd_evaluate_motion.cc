// `bailando evaluate-motion`: Bailando's dance metrics (FID_k, FID_g, Div_k, Div_g, BAS), the
// collapse measures and the plausibility measures (foot skating, PFC, ground penetration, bone
// stretch, rotation turns) of a folder of generated dances against a folder of reference dances
// (core/metrics/motion_evaluation.h, docs/metrics.md).
#include <array>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/audio/music_features.h"
#include "core/common/constants.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "core/metrics/motion_evaluation.h"
#include "tools/bailando/command.h"

namespace bailando::cli {
namespace {

// Audio the music front end decodes (core/audio/music_features.h), tried after "<base>.npy".
constexpr std::array<const char*, 5> kAudioExtensions = {".wav", ".flac", ".ogg", ".opus", ".mp3"};

// The 60 fps beat column of a clip's music in `dir`: "<base>.npy" ((T, 438) 60 fps features) or
// an audio file "<base>.<ext>" through the 60 fps front end. Sets clip->has_music when found.
absl::Status FindMusic(const std::string& dir, metrics::MotionClip* clip) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::path features = fs::path(dir) / (clip->name + ".npy");
  std::vector<float> beat60;
  std::string source;
  if (fs::exists(features, error)) {
    source = features.string();
    ASSIGN_OR_RETURN(const FloatRows music, ReadFloatRows(source, {kMusicFeatureDim}, 1));
    beat60.resize(music.rows);
    for (int64_t t = 0; t < music.rows; ++t) {
      beat60[t] = music.values[t * kMusicFeatureDim + kBeatColumn];
    }
  } else {
    for (const char* ext : kAudioExtensions) {
      const fs::path audio = fs::path(dir) / (clip->name + ext);
      if (!fs::exists(audio, error)) continue;
      source = audio.string();
      absl::StatusOr<MusicFeatures> music = ExtractFeaturesFromFile(source, FeatureProfile::k60Fps);
      if (!music.ok()) {
        return absl::Status(music.status().code(),
                            absl::StrCat(source, ": ", music.status().message()));
      }
      beat60.resize(music->num_frames);
      for (int64_t t = 0; t < music->num_frames; ++t) {
        beat60[t] = static_cast<float>(music->features[t * kMusicFeatureDim + kBeatColumn]);
      }
      break;
    }
  }
  if (source.empty()) return absl::OkStatus();
  // 60 fps features have about as many frames as the dance; 7.5 fps ones an eighth.
  if (static_cast<int64_t>(beat60.size()) * 2 < clip->frames) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %d music frames for a dance of %d frames: the Beat Align Score needs the 60 fps "
        "features (T, 438) or the audio, not the 7.5 fps features",
        source, beat60.size(), clip->frames));
  }
  clip->has_music = true;
  clip->beat60 = std::move(beat60);
  return absl::OkStatus();
}

class EvaluateMotionCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--generated", generated_dir_,
                   "folder of generated dances: <base>.npy (T, 24, 3) float32 world joints, "
                   "metres, y up, 60 fps (what `generate` writes), optionally <base>.codes.npy")
        ->required();
    app.add_option("--reference", reference_dir_, "folder of reference dances, the same format")
        ->required();
    app.add_option("--music", music_dir_,
                   "folder of the music of the generated dances, for the Beat Align Score: "
                   "<base>.npy (T, 438) 60 fps features or <base>.{wav,flac,ogg,opus,mp3}");
    floor_option_ = app.add_option(
        "--floor-height", floor_height_,
        "floor height (y, metres, in the joints' frame) for the foot skating and the "
        "ground penetration; default: Lodge's, under each clip's first-frame toes");
    app.add_option("--floor-window", floor_window_,
                   "seconds > 0: the foot skating's floor follows the dancer, the lowest toe over "
                   "a centred window this long (for dances that drift up or down; not Lodge's)");
    app.add_option("--model", model_dir_,
                   "take the rest skeleton for the rotation turns from this model folder (what "
                   "the service streams); default: each clip's median bone lengths");
    app.add_option("--out", out_path_, "metrics JSON to write (docs/metrics.md)")->required();
  }

  absl::Status Run() override {
    if (floor_option_->count() > 0) {
      if (!std::isfinite(floor_height_)) {
        return absl::InvalidArgumentError("--floor-height must be a finite height in metres");
      }
      options_.floor_height = floor_height_;
    }
    if (!std::isfinite(floor_window_) || floor_window_ < 0) {
      return absl::InvalidArgumentError("--floor-window must be a number of seconds >= 0");
    }
    options_.floor_window_seconds = floor_window_;
    if (!model_dir_.empty()) {
      ASSIGN_OR_RETURN(const std::shared_ptr<DanceModel> model, DanceModel::Load(model_dir_));
      options_.skeleton = model->info().rest_skeleton;
    }
    ASSIGN_OR_RETURN(const std::vector<std::string> generated_paths,
                     metrics::ListMotionDir(generated_dir_));
    ASSIGN_OR_RETURN(const std::vector<std::string> reference_paths,
                     metrics::ListMotionDir(reference_dir_));
    if (!music_dir_.empty()) {
      std::error_code error;
      if (!std::filesystem::is_directory(music_dir_, error)) {
        return absl::NotFoundError(absl::StrCat(music_dir_, ": no such folder (--music)"));
      }
    }
    ASSIGN_OR_RETURN(const std::vector<metrics::ClipMeasures> generated,
                     Measure(generated_paths, /*music_required=*/true));
    ASSIGN_OR_RETURN(const std::vector<metrics::ClipMeasures> reference,
                     Measure(reference_paths, /*music_required=*/false));
    ASSIGN_OR_RETURN(const metrics::MotionEvaluation e,
                     metrics::EvaluateMeasured(generated, reference));
    RETURN_IF_ERROR(WriteFileAtomically(out_path_, metrics::MotionEvaluationJson(e)));

    const metrics::SetReport& g = e.generated;
    const metrics::SetReport& r = e.reference;
    std::cout << absl::StrFormat("%-22s %12s %12s\n", "", "generated", "reference");
    std::cout << absl::StrFormat("%-22s %12d %12d\n", "clips", g.clips, r.clips);
    std::cout << absl::StrFormat("%-22s %12.6g\n", "FID_k", e.fid_k.fid);
    std::cout << absl::StrFormat("%-22s %12.6g\n", "FID_g", e.fid_g.fid);
    std::cout << absl::StrFormat("%-22s %12.6g %12.6g\n", "Div_k", g.div_k, r.div_k);
    std::cout << absl::StrFormat("%-22s %12.6g %12.6g\n", "Div_g", g.div_g, r.div_g);
    if (g.bas.has_value()) {
      std::cout << absl::StrFormat("%-22s %12.4f", "BAS", *g.bas);
      if (r.bas.has_value()) std::cout << absl::StrFormat(" %12.4f", *r.bas);
      std::cout << "\n";
    }
    std::cout << absl::StrFormat("%-22s %12.4f %12.4f\n", "frozen fraction", g.frozen_fraction,
                                 r.frozen_fraction);
    std::cout << absl::StrFormat("%-22s %12.4f %12.4f\n", "mean joint speed m/s",
                                 g.mean_joint_speed, r.mean_joint_speed);
    if (g.codes_clips > 0) {
      std::cout << absl::StrFormat("%-22s %5.1f / %5.1f\n", "distinct codes up/down", g.distinct_up,
                                   g.distinct_down);
    }
    PrintPlausibility(g.plausibility, r.plausibility);
    if (e.fid_k.eps_fallback || e.fid_g.eps_fallback) {
      std::cerr << "evaluate-motion: a covariance product was singular; the FID used the "
                   "original's 1e-5 diagonal offset\n";
    }
    if (e.reference_constant_k > 0 || e.reference_constant_g > 0) {
      std::cerr << absl::StrFormat(
          "evaluate-motion: %d kinetic and %d geometric feature columns are constant in the "
          "reference set; the normalisation divides them by 1e-10 (as the original does)\n",
          e.reference_constant_k, e.reference_constant_g);
    }
    std::cerr << "wrote " << out_path_ << "\n";
    return absl::OkStatus();
  }

 private:
  // Reads, finds the music of (with --music) and measures one clip at a time, so that a large
  // reference folder never has all its joints in memory.
  absl::StatusOr<std::vector<metrics::ClipMeasures>> Measure(const std::vector<std::string>& paths,
                                                             bool music_required) const {
    std::vector<metrics::ClipMeasures> out;
    for (const std::string& path : paths) {
      ASSIGN_OR_RETURN(metrics::MotionClip clip, metrics::ReadMotionClip(path));
      if (!music_dir_.empty()) {
        RETURN_IF_ERROR(FindMusic(music_dir_, &clip));
        if (music_required && !clip.has_music) {
          return absl::InvalidArgumentError(absl::StrCat(clip.path, ": no music for this clip in ",
                                                         music_dir_, " (", clip.name, ".npy or ",
                                                         clip.name, ".wav/.flac/.ogg/.opus/.mp3)"));
        }
      }
      ASSIGN_OR_RETURN(metrics::ClipMeasures m, metrics::MeasureClip(clip, options_));
      out.push_back(std::move(m));
    }
    return out;
  }

  static void PrintPlausibility(const metrics::PlausibilitySummary& g,
                                const metrics::PlausibilitySummary& r) {
    auto row = [](const char* name, const std::optional<double>& a,
                  const std::optional<double>& b) {
      auto cell = [](const std::optional<double>& v) {
        return v.has_value() ? absl::StrFormat(" %12.6g", *v) : absl::StrFormat(" %12s", "-");
      };
      std::cout << absl::StrFormat("%-22s", name) << cell(a) << cell(b) << "\n";
    };
    row("foot skating ratio", g.foot_skating_ratio, r.foot_skating_ratio);
    row("PFC", g.pfc, r.pfc);
    row("ground penetration mm", g.ground_penetration_mm, r.ground_penetration_mm);
    row("bone length CV", g.bone_length_cv, r.bone_length_cv);
    row("max rotation turn deg", g.max_rotation_turn_deg, r.max_rotation_turn_deg);
    if (g.rotation_refused_clips > 0 || r.rotation_refused_clips > 0) {
      std::cerr << absl::StrFormat(
          "evaluate-motion: the inverse kinematics refused %d generated and %d reference clips "
          "(no rotation turn for them; metrics.json \"rotation_error\" says why)\n",
          g.rotation_refused_clips, r.rotation_refused_clips);
    }
  }

  std::string generated_dir_, reference_dir_, music_dir_, model_dir_, out_path_;
  double floor_height_ = 0;
  double floor_window_ = 0;
  CLI::Option* floor_option_ = nullptr;
  metrics::PlausibilityOptions options_;
};

BAILANDO_REGISTER_COMMAND(EvaluateMotionCommand, "evaluate-motion",
                          "FID_k/g, Div_k/g, BAS and collapse measures of generated dances "
                          "against reference dances (folders of joints .npy)");

}  // namespace
}  // namespace bailando::cli
