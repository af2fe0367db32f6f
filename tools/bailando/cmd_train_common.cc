// Shared flag handling of the training sub-commands.
#include "tools/bailando/cmd_train_common.h"

#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "tools/bailando/command.h"

namespace bailando::cli {

void AddDataFlags(ArgParser& parser, const std::string& default_split) {
  parser.AddFlag("data", "training data: a corpus directory (bailando synth-corpus), or Bailando's folder of per-clip "
                         "60 fps JSON files (with --data-format bailando)");
  parser.AddFlag("data-format", "corpus | bailando", "corpus");
  parser.AddFlag("music-dir", "bailando format: the folder of 7.5 fps music JSON files (aistpp_music_feat_7.5fps)");
  parser.AddFlag("split", "corpus split: train | heldout | all", default_split);
  parser.AddFlag("max-clips", "use only the first N clips (0 = all)", "0");
}

absl::StatusOr<train::DataSpec> DataSpecFromFlags(const ArgParser& parser) {
  train::DataSpec spec;
  ASSIGN_OR_RETURN(spec.dir, parser.String("data"));
  ASSIGN_OR_RETURN(std::string format, parser.String("data-format"));
  ASSIGN_OR_RETURN(spec.format, train::ParseDataFormat(format));
  if (parser.Has("music-dir")) {
    ASSIGN_OR_RETURN(spec.music_dir, parser.String("music-dir"));
  }
  if (spec.format == train::DataFormat::kBailando && spec.music_dir.empty()) {
    return absl::InvalidArgumentError("--data-format bailando needs --music-dir (the 7.5 fps music folder)");
  }
  ASSIGN_OR_RETURN(spec.split, parser.String("split"));
  ASSIGN_OR_RETURN(spec.max_clips, parser.Int("max-clips"));
  if (spec.max_clips < 0) return absl::InvalidArgumentError("--max-clips must be >= 0");
  return spec;
}

void AddRunFlags(ArgParser& parser) {
  parser.AddFlag("config", "config file: the model config plus a \"training\" object (configs/demo.json)");
  parser.AddFlag("out", "run directory: the final model directory, checkpoint/ and train_log.jsonl");
  parser.AddSwitch("resume", "continue from --out's checkpoint (same config, seed and data)");
  parser.AddFlag("iterations", "override the stage's iterations (0 = the config's)", "0");
  parser.AddFlag("stop-after", "stop after this many iterations with a checkpoint, without a final model (0 = run to the end)",
                 "0");
  parser.AddFlag("seed", "override training.seed");
  parser.AddFlag("threads", "LibTorch intra-op threads (0 = all cores)", "0");
  parser.AddFlag("storage", "dtype of the final model's weights: f32 | f16 | bf16", "f32");
}

absl::StatusOr<model::TensorDtype> ParseStorage(const std::string& name) {
  if (name == "f32") return model::TensorDtype::kF32;
  if (name == "f16") return model::TensorDtype::kF16;
  if (name == "bf16") return model::TensorDtype::kBF16;
  return absl::InvalidArgumentError(absl::StrCat("--storage ", name, ": expected f32, f16 or bf16"));
}

absl::StatusOr<StageSetup> StageSetupFromFlags(const ArgParser& parser) {
  StageSetup s;
  ASSIGN_OR_RETURN(std::string config_path, parser.String("config"));
  ASSIGN_OR_RETURN(s.model_config, model::ModelConfig::ReadFile(config_path));
  ASSIGN_OR_RETURN(s.training, train::TrainingConfig::ReadFile(config_path));
  if (parser.Has("seed")) {
    ASSIGN_OR_RETURN(int64_t seed, parser.Int("seed"));
    if (seed < 0) return absl::InvalidArgumentError("--seed must be >= 0");
    s.training.seed = static_cast<uint64_t>(seed);
  }
  ASSIGN_OR_RETURN(s.run.out_dir, parser.String("out"));
  s.run.resume = parser.Switch("resume");
  ASSIGN_OR_RETURN(s.run.iterations, parser.Int("iterations"));
  ASSIGN_OR_RETURN(s.run.stop_after, parser.Int("stop-after"));
  if (s.run.iterations < 0 || s.run.stop_after < 0) {
    return absl::InvalidArgumentError("--iterations and --stop-after must be >= 0");
  }
  ASSIGN_OR_RETURN(std::string storage, parser.String("storage"));
  ASSIGN_OR_RETURN(s.run.storage, ParseStorage(storage));
  ASSIGN_OR_RETURN(int64_t threads, parser.Int("threads"));
  if (threads < 0 || threads > 1024) return absl::InvalidArgumentError("--threads must be in [0, 1024]");
  train::SetTrainingThreads(static_cast<int>(threads));
  s.run.log = &std::cerr;
  return s;
}

absl::StatusOr<std::vector<train::DanceClip>> LoadClipsForStage(const train::DataSpec& spec, int64_t min_music_frames) {
  ASSIGN_OR_RETURN(train::LoadedClips loaded, train::LoadClips(spec, min_music_frames));
  double seconds = 0;
  for (const train::DanceClip& c : loaded.clips) seconds += static_cast<double>(c.num_frames) / 60.0;
  std::cerr << "data: " << loaded.clips.size() << " clips (" << static_cast<int64_t>(seconds) << " s) from " << spec.dir;
  if (spec.format == train::DataFormat::kCorpus) std::cerr << " [" << spec.split << "]";
  std::cerr << "\n";
  for (const std::string& s : loaded.skipped) std::cerr << "data: skipped " << s << "\n";
  return std::move(loaded.clips);
}

int FailWith(const absl::Status& status) {
  std::cerr << "error: " << status.message() << "\n";
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kFailedPrecondition:
      return kExitBadInput;
    default:
      return kExitFailure;
  }
}

int FinishStage(const std::string& stage, const absl::StatusOr<train::StageResult>& result) {
  if (!result.ok()) return FailWith(result.status());
  std::cerr << stage << ": " << result->steps_done << "/" << result->total_steps << " steps"
            << (result->finished ? "" : " (stopped early; --resume continues)") << " in "
            << train::FormatDuration(result->seconds);
  for (const auto& [name, value] : result->last_metrics) std::cerr << " " << name << " " << value;
  std::cerr << "\n";
  return kExitOk;
}

}  // namespace bailando::cli
