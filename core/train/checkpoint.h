// Resumable training checkpoints. A run directory RUN/ holds, besides the final model,
// RUN/checkpoint/:
//   model/                the current weights as a model directory (SaveModel, F32): the service
//                         and `bailando generate` load it as is;
//   optimizer-<name>.pt   each optimizer's state (LibTorch archive: Adam moments and step counts);
//   state.safetensors     the trainer's other tensors (EMA codebook sums, rollout codes, ...);
//   state.json            stage, step, seed, the training and model configs and the data it ran on.
// Random numbers are a function of (seed, step) (window_sampler.h), so step + seed restore them.
// A checkpoint is written beside the old one and renamed over it, so a crash never leaves a
// half-written checkpoint.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/model_io.h"
#include "nlohmann/json.hpp"

namespace bailando::train {

struct CheckpointState {
  std::string stage;  // "vqvae", "gpt", "actor_critic"
  int64_t step = 0;   // iterations done
  int64_t total_steps = 0;
  uint64_t seed = 0;
  std::string training_config_json;                 // TrainingConfig::ToJson()
  std::string data_fingerprint;                     // clip names and lengths
  nlohmann::json extra = nlohmann::json::object();  // stage-specific scalars
};

using NamedOptimizers = std::vector<std::pair<std::string, torch::optim::Optimizer*>>;
using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

std::string CheckpointDir(const std::string& run_dir);
bool HasCheckpoint(const std::string& run_dir);

absl::Status SaveCheckpoint(const std::string& run_dir, const model::BailandoModel& model,
                            const NamedOptimizers& optimizers, const NamedTensors& tensors,
                            const CheckpointState& state);

struct LoadedCheckpoint {
  CheckpointState state;
  std::map<std::string, torch::Tensor> tensors;  // state.safetensors
};

// Copies the checkpoint's weights into `model` (whose config must equal the checkpoint's), restores
// the optimizers named in `optimizers` that the checkpoint has (they must be built over the same
// parameters in the same order), and returns the state. `expected` is checked against the state:
// a different stage, training config, seed or data is a FailedPrecondition error.
absl::StatusOr<LoadedCheckpoint> LoadCheckpoint(const std::string& run_dir,
                                                model::BailandoModel* model,
                                                const NamedOptimizers& optimizers,
                                                const CheckpointState& expected);

// Creates the run directory. A fresh start (not resuming) removes an old checkpoint and log there.
absl::Status PrepareRunDir(const std::string& run_dir, bool resume);
std::string TrainLogPath(const std::string& run_dir);  // RUN/train_log.jsonl

// "3 clips: a:240, b:480, ..." style digest of the data, to refuse resuming on other data.
std::string DataFingerprint(const std::vector<std::pair<std::string, int64_t>>& clips);

}  // namespace bailando::train
