// Flags and plumbing shared by the training sub-commands (train-vqvae, train-gpt, finetune-ac,
// evaluate, export-model): data source flags, the config file, run options, exit codes.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "core/model/model_config.h"
#include "core/train/dataset.h"
#include "core/train/run_options.h"
#include "core/train/train_config.h"
#include "tools/bailando/args.h"

namespace bailando::cli {

// --data, --data-format, --music-dir, --split, --max-clips.
void AddDataFlags(ArgParser& parser, const std::string& default_split);
absl::StatusOr<train::DataSpec> DataSpecFromFlags(const ArgParser& parser);

// --config, --out, --resume, --iterations, --stop-after, --seed, --threads, --storage.
void AddRunFlags(ArgParser& parser);

struct StageSetup {
  model::ModelConfig model_config;
  train::TrainingConfig training;
  train::RunOptions run;
};
// Reads the config file, applies --seed, sets LibTorch's thread count.
absl::StatusOr<StageSetup> StageSetupFromFlags(const ArgParser& parser);

// Loads and aligns the clips and prints what was read (and skipped) to stderr.
absl::StatusOr<std::vector<train::DanceClip>> LoadClipsForStage(const train::DataSpec& spec, int64_t min_music_frames);

absl::StatusOr<model::TensorDtype> ParseStorage(const std::string& name);  // f32 | f16 | bf16

// Prints the error; 2 for bad arguments / input / preconditions, 1 otherwise.
int FailWith(const absl::Status& status);

// Prints the stage's summary line; 0 when finished (or stopped as asked).
int FinishStage(const std::string& stage, const absl::StatusOr<train::StageResult>& result);

}  // namespace bailando::cli
