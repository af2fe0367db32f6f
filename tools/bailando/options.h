// Option groups several `bailando` sub-commands share: start codes, thread counts, precision,
// weight storage, and the data and run flags of the training stages.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/generation/dance_model.h"
#include "core/model/model_config.h"
#include "core/model/precision.h"
#include "core/model/safetensors.h"
#include "core/motion/motion_cleanup.h"
#include "core/train/dataset.h"
#include "core/train/run_options.h"
#include "core/train/train_config.h"

namespace bailando::cli {

// --start-codes UP,DOWN (default: the model config's).
struct StartCodesOption {
  std::vector<int64_t> codes;
  void AddTo(CLI::App& app);
  void ApplyTo(SessionOptions* options) const;
};

// --threads N: LibTorch intra-op threads, 0 = LibTorch's default (all cores).
CLI::Option* AddThreadsOption(CLI::App& app, int* threads);

// --precision fp32 | bf16 | int8: the GPT's linear-layer arithmetic (core/model/precision.h);
// default: the model config's "precision", else fp32.
struct PrecisionOption {
  std::string name;  // "" = the model config's default
  void AddTo(CLI::App& app);
  std::optional<model::Precision> Value() const;  // after the option's own check
};
// On stderr when the model runs another precision than asked (bf16 without CPU support), e.g.
// "precision: bf16 requested but this CPU has no AVX512-BF16 instructions: running fp32".
void ReportPrecisionFallback(const ModelInfo& info);

// --cleanup none | rigid | foot-lock (core/motion/motion_cleanup.h) and --foot-contacts-out
// (generate and export).
struct CleanupOptions {
  std::string name = "none";
  std::string contacts_path;  // "" = no foot contacts file
  void AddTo(CLI::App& app);
  motion::MotionCleanup Value() const;  // after the option's own check
};
// The foot contacts sidecar: (frames, 4) uint8 .npy, columns left ankle, right ankle, left toe,
// right toe (motion::kFootContactJoints), 1 = in contact (docs/motion.md, "Foot contacts").
absl::Status WriteFootContacts(const std::string& path, const std::vector<uint8_t>& contacts,
                               int64_t frames);
// On stderr, what a cleanup did to `raw` ((frames, 24, 3)): how far the joints moved (mean, max)
// over all frames and over the frames without any foot contact (cleaned.foot_contacts, which
// must be filled), in millimetres; nothing for kNone. With kFootLock also what the lock did
// (cleaned.foot_lock: leg-frames pinned, out of reach, pivoting; steps; pins let go to keep the
// legs apart; frames lifted).
void ReportCleanup(motion::MotionCleanup cleanup, absl::Span<const float> raw,
                   const motion::CleanedMotion& cleaned);

// --storage / --dtype f32 | f16 | bf16.
CLI::Option* AddStorageOption(CLI::App& app, const std::string& name, std::string* storage);
model::TensorDtype StorageDtype(const std::string& name);  // after the option's own check

// --data, --data-format, --music-dir, --split, --max-clips.
struct DataOptions {
  std::string dir;
  std::string format = "corpus";
  std::string music_dir;
  std::string split;
  int64_t max_clips = 0;
  void AddTo(CLI::App& app, const std::string& default_split);
  absl::StatusOr<train::DataSpec> Spec() const;
};

// Loads and aligns the clips and prints what was read (and skipped) to stderr.
absl::StatusOr<std::vector<train::DanceClip>> LoadClipsForStage(const train::DataSpec& spec,
                                                                int64_t min_music_frames);

// --config, --out, --resume, --iterations, --stop-after, --seed, --threads, --storage.
struct RunFlags {
  std::string config;
  std::string out;
  bool resume = false;
  int64_t iterations = 0;
  int64_t stop_after = 0;
  int64_t seed = -1;  // -1: the config's training.seed
  int threads = 0;
  std::string storage = "f32";
  void AddTo(CLI::App& app);
};

struct StageSetup {
  model::ModelConfig model_config;
  train::TrainingConfig training;
  train::RunOptions run;
};
// Reads the config file, applies --seed, sets LibTorch's thread count.
absl::StatusOr<StageSetup> SetUpStage(const RunFlags& flags);

// Prints the stage's summary line; OK when finished (or stopped as asked).
absl::Status ReportStage(const std::string& stage,
                         const absl::StatusOr<train::StageResult>& result);

}  // namespace bailando::cli
