// Models as the trainers need them: the per-stage model config derived from a config file, fresh
// or loaded models whose tensors the process owns (not a read-only mapping), copying the trained
// parts of one stage's model into the next one's, and parameter lists per trained part.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/model_io.h"

namespace bailando::train {

// The model config of a stage. The VQ-VAE and GPT stages train CrossCondGPT2 (no critic_net);
// the actor-critic stage needs the file's critic_net (CrossCondGPT2AC). Fails when it is absent.
absl::StatusOr<model::ModelConfig> StageModelConfig(const model::ModelConfig& file_config, bool with_critic);

// InitModel (the original's initialisation) with owned tensors.
absl::StatusOr<model::BailandoModel> NewTrainingModel(const model::ModelConfig& config, uint64_t seed);
// LoadModel, then every tensor copied into owned memory and the file mapping released.
absl::StatusOr<model::BailandoModel> LoadTrainingModel(const std::string& dir);

// Copies every stored tensor of `to` whose name starts with `prefix` from `from` (same name and
// shape required; the message names the first mismatch). Returns the number copied.
absl::StatusOr<int64_t> CopyTensors(const model::BailandoModel& from, model::BailandoModel* to, const std::string& prefix);

// Parameters of modules, in registration order (deterministic, as optimizers need for resuming).
std::vector<torch::Tensor> Parameters(const torch::nn::Module& module);
std::vector<torch::Tensor> Parameters(const std::vector<const torch::nn::Module*>& modules);

// Fails with a message naming the first non-finite stored tensor.
absl::Status CheckFinite(const model::BailandoModel& model);

// Bytes the model's weights take in a storage dtype (for size reports).
int64_t WeightBytes(const model::BailandoModel& model, model::TensorDtype storage);

}  // namespace bailando::train
