// Shared option groups of the `bailando` sub-commands.
#include "tools/bailando/options.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/constants.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/train/progress.h"

namespace bailando::cli {

void StartCodesOption::AddTo(CLI::App& app) {
  app.add_option("--start-codes", codes,
                 "start codes UP,DOWN standing for the first music frame (default: the model "
                 "config's, 423,12 for AIST++)")
      ->delimiter(',')
      ->expected(2)
      ->check(CLI::NonNegativeNumber);
}

void StartCodesOption::ApplyTo(SessionOptions* options) const {
  if (codes.size() != 2) return;
  options->start_up = codes[0];
  options->start_down = codes[1];
}

CLI::Option* AddThreadsOption(CLI::App& app, int* threads) {
  return app.add_option("--threads", *threads, "intra-op threads (0 = all cores)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
}

void PrecisionOption::AddTo(CLI::App& app) {
  app.add_option("--precision", name,
                 "GPT linear-layer arithmetic: fp32 (exact, the reference's numbers), bf16 (CPUs "
                 "with AVX512-BF16, else fp32) or int8 (default: the model config's "
                 "\"precision\", else fp32)")
      ->check(CLI::Validator(
          [](std::string& value) {
            const absl::StatusOr<model::Precision> parsed = model::ParsePrecision(value);
            return parsed.ok() ? std::string() : std::string(parsed.status().message());
          },
          "fp32|bf16|int8"));
}

std::optional<model::Precision> PrecisionOption::Value() const {
  if (name.empty()) return std::nullopt;
  return model::ParsePrecision(name).value();
}

void CleanupOptions::AddTo(CLI::App& app) {
  app.add_option("--cleanup", name,
                 "what is done to the joints before they are written (docs/motion.md, "
                 "\"Cleanup\"): none (as generated), rigid (forward kinematics on the model's "
                 "fixed skeleton), foot-lock (rigid, feet pinned while in contact, no joint under "
                 "the floor)")
      ->check(CLI::IsMember(motion::MotionCleanupNames()))
      ->capture_default_str();
  app.add_option("--foot-contacts-out", contacts_path,
                 "also write the foot contacts, (T, 4) uint8 .npy: left ankle, right ankle, left "
                 "toe, right toe, 1 = in contact (docs/motion.md, \"Foot contacts\")");
}

motion::MotionCleanup CleanupOptions::Value() const {
  return motion::MotionCleanupFromName(name).value();
}

absl::Status WriteFootContacts(const std::string& path, const std::vector<uint8_t>& contacts,
                               int64_t frames) {
  NpyArray array;
  array.dtype = NpyDtype::kUInt8;
  array.shape = {frames, motion::kNumFootContacts};
  array.data = contacts;
  return WriteNpy(path, array);
}

void ReportCleanup(motion::MotionCleanup cleanup, absl::Span<const float> raw,
                   const motion::CleanedMotion& cleaned) {
  if (cleanup == motion::MotionCleanup::kNone) return;
  double sum = 0, max = 0, free_sum = 0;
  int64_t free_frames = 0;
  for (int64_t f = 0; f < cleaned.num_frames; ++f) {
    bool contact = false;
    for (int c = 0; c < motion::kNumFootContacts; ++c) {
      contact |= cleaned.foot_contacts[f * motion::kNumFootContacts + c] != 0;
    }
    free_frames += contact ? 0 : 1;
    for (int j = 0; j < kNumJoints; ++j) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d =
            cleaned.joints[(f * kNumJoints + j) * 3 + c] - raw[(f * kNumJoints + j) * 3 + c];
        d2 += d * d;
      }
      const double mm = 1000 * std::sqrt(d2);
      sum += mm;
      max = std::max(max, mm);
      if (!contact) free_sum += mm;
    }
  }
  const double joints = static_cast<double>(kNumJoints);
  std::cerr << absl::StrFormat(
      "cleanup %s: the joints moved by mean %.2f mm, max %.2f mm; in the %d frames without a foot "
      "contact by mean %.2f mm\n",
      motion::MotionCleanupName(cleanup), sum / (joints * std::max<int64_t>(1, cleaned.num_frames)),
      max, free_frames, free_frames > 0 ? free_sum / (joints * free_frames) : 0.0);
  if (cleanup != motion::MotionCleanup::kFootLock) return;
  const motion::FootLockStats& lock = cleaned.foot_lock;
  std::cerr << absl::StrFormat(
      "foot lock: %d leg-frames pinned (%d out of the leg's reach: moved to where it reaches; %d "
      "pivoting on the toe), %d steps (the generated foot %.2f m away), %d pins let go to keep "
      "the legs %.2f m apart, the root lifted in %d frames\n",
      lock.pinned, lock.out_of_reach, lock.pivoting, lock.stepped, motion::kMaxPinDrift,
      lock.kept_apart, motion::kMinLegGap, lock.lifted_frames);
}

void ReportPrecisionFallback(const ModelInfo& info) {
  if (!info.precision_fallback_reason.empty()) {
    std::cerr << "precision: " << info.precision_fallback_reason << "\n";
  }
}

CLI::Option* AddStorageOption(CLI::App& app, const std::string& name, std::string* storage) {
  return app
      .add_option(name, *storage, "weight storage: f32, f16 or bf16 (widened to f32 on load)")
      ->check(CLI::IsMember({"f32", "f16", "bf16"}))
      ->capture_default_str();
}

model::TensorDtype StorageDtype(const std::string& name) {
  if (name == "f16") return model::TensorDtype::kF16;
  if (name == "bf16") return model::TensorDtype::kBF16;
  return model::TensorDtype::kF32;
}

void DataOptions::AddTo(CLI::App& app, const std::string& default_split) {
  split = default_split;
  app.add_option("--data", dir,
                 "training data: a corpus folder (bailando synth-corpus), or Bailando's folder of "
                 "per-clip 60 fps JSON files (with --data-format bailando)")
      ->required();
  app.add_option("--data-format", format, "corpus | bailando")
      ->check(CLI::IsMember({"corpus", "bailando"}))
      ->capture_default_str();
  app.add_option("--music-dir", music_dir,
                 "bailando format: the folder of 7.5 fps music JSON files "
                 "(aistpp_music_feat_7.5fps)");
  app.add_option("--split", split, "corpus split: train | validation | heldout | all")
      ->check(CLI::IsMember({"train", "validation", "heldout", "all"}))
      ->capture_default_str();
  app.add_option("--max-clips", max_clips, "use only the first N clips (0 = all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

absl::StatusOr<train::DataSpec> DataOptions::Spec() const {
  train::DataSpec spec;
  spec.dir = dir;
  ASSIGN_OR_RETURN(spec.format, train::ParseDataFormat(format));
  spec.music_dir = music_dir;
  if (spec.format == train::DataFormat::kBailando && spec.music_dir.empty()) {
    return absl::InvalidArgumentError(
        "--data-format bailando needs --music-dir (the 7.5 fps music folder)");
  }
  spec.split = split;
  spec.max_clips = max_clips;
  return spec;
}

absl::StatusOr<std::vector<train::DanceClip>> LoadClipsForStage(const train::DataSpec& spec,
                                                                int64_t min_music_frames) {
  ASSIGN_OR_RETURN(train::LoadedClips loaded, train::LoadClips(spec, min_music_frames));
  double seconds = 0;
  for (const train::DanceClip& c : loaded.clips) seconds += c.num_frames / kDanceFps;
  std::cerr << "data: " << loaded.clips.size() << " clips (" << static_cast<int64_t>(seconds)
            << " s) from " << spec.dir;
  if (spec.format == train::DataFormat::kCorpus) std::cerr << " [" << spec.split << "]";
  std::cerr << "\n";
  for (const std::string& s : loaded.skipped) std::cerr << "data: skipped " << s << "\n";
  return std::move(loaded.clips);
}

void RunFlags::AddTo(CLI::App& app) {
  app.add_option("--config", config,
                 "config file: the model config plus a \"training\" object (configs/demo.json)")
      ->required();
  app.add_option("--out", out,
                 "run folder: the final model folder, checkpoint/ and train_log.jsonl")
      ->required();
  app.add_flag("--resume", resume, "continue from --out's checkpoint (same config, seed and data)");
  app.add_option("--iterations", iterations, "override the stage's iterations (0 = the config's)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--stop-after", stop_after,
                 "stop after this many iterations with a checkpoint, without a final model "
                 "(0 = run to the end)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "override training.seed")->check(CLI::NonNegativeNumber);
  AddThreadsOption(app, &threads);
  AddStorageOption(app, "--storage", &storage);
}

absl::StatusOr<StageSetup> SetUpStage(const RunFlags& flags) {
  StageSetup s;
  ASSIGN_OR_RETURN(s.model_config, model::ModelConfig::ReadFile(flags.config));
  ASSIGN_OR_RETURN(s.training, train::TrainingConfig::ReadFile(flags.config));
  if (flags.seed >= 0) s.training.seed = static_cast<uint64_t>(flags.seed);
  s.run.out_dir = flags.out;
  s.run.resume = flags.resume;
  s.run.iterations = flags.iterations;
  s.run.stop_after = flags.stop_after;
  s.run.storage = StorageDtype(flags.storage);
  train::SetTrainingThreads(flags.threads);
  s.run.log = &std::cerr;
  return s;
}

absl::Status ReportStage(const std::string& stage,
                         const absl::StatusOr<train::StageResult>& result) {
  RETURN_IF_ERROR(result.status());
  std::cerr << stage << ": " << result->steps_done << "/" << result->total_steps << " steps"
            << (result->finished ? "" : " (stopped early; --resume continues)") << " in "
            << train::FormatDuration(result->seconds);
  for (const auto& [name, value] : result->last_metrics) std::cerr << " " << name << " " << value;
  std::cerr << "\n";
  return absl::OkStatus();
}

}  // namespace bailando::cli
