// A Bailando model in memory (config + SepVQVAER + CrossCondGPT2 modules) and its model directory
// on disk: config.json + weights.safetensors (docs/model-format.md). Loading validates every
// tensor; saving writes what loading reads; init-model builds a seeded random model.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/gpt.h"
#include "core/model/model_config.h"
#include "core/model/safetensors.h"
#include "core/model/vqvae.h"

namespace bailando::model {

inline constexpr const char* kConfigFileName = "config.json";
inline constexpr const char* kWeightsFileName = "weights.safetensors";

struct BailandoModel {
  ModelConfig config;
  std::string config_json;  // config.json as read (or as written by Save)
  SepVQVAER vqvae{nullptr};
  CrossCondGPT2 gpt{nullptr};
  // Keeps the mapped weights alive while tensors point into them (null for in-memory models).
  std::shared_ptr<const SafetensorsFile> weights_file;

  // Parameter + codebook elements (what the weights file stores).
  int64_t num_parameters() const;
};

// The tensors a model directory stores, with their state_dict names: every parameter and buffer
// of both modules except the attention masks (constants rebuilt from block_size).
std::vector<std::pair<std::string, torch::Tensor>> StoredTensors(const BailandoModel& model);
// Every state_dict key of the original checkpoints (StoredTensors plus the masks), for parity
// tests.
std::vector<std::pair<std::string, torch::Tensor>> StateDict(const BailandoModel& model);

// Builds the modules for a validated config, with LibTorch's default initialisation, in eval mode.
absl::StatusOr<BailandoModel> BuildModel(const ModelConfig& config);

// A random model as the original code initialises one: VQ-VAE convs with PyTorch's default
// (Kaiming-uniform) init, GPT Linear/Embedding N(0, 0.02) with zero biases, LayerNorm 1 / 0,
// pos_emb 0. The codebooks (zeros in the original until the first training batch picks encoder
// outputs) get N(0, 1) entries so that a random model encodes and decodes non-trivially.
// Deterministic for a seed; serialised internally (it reseeds the global LibTorch generator).
absl::StatusOr<BailandoModel> InitModel(const ModelConfig& config, uint64_t seed);

// Loads `dir`/config.json and `dir`/weights.safetensors. F32 tensors are used in place from the
// mapping when 4-byte aligned (copied otherwise), all as views of one storage over the file;
// F16 / BF16 are widened to F32. The tensors the GPT step engine stacks (attention key / value /
// query, head_up / head_down) are then views too when they lie back to back in the file (as
// SaveModel writes them), else copied once into stacked buffers: either way the engine uses
// them as they are. The modules are built without random initialisation (every parameter is
// overwritten; the global generator is not touched), and the file's pages of copied tensors are
// released, so that a load costs about one pass over the weights in time and one copy in memory.
// Every missing, unexpected, mis-shaped, wrongly typed or non-finite tensor is an error naming
// it.
absl::StatusOr<BailandoModel> LoadModel(const std::string& dir);

// Writes config.json (config.ToJson()) and weights.safetensors (StoredTensors in `storage`:
// kF32, kF16 or kBF16, each stack group's members back to back) into `dir`, creating it if
// needed.
absl::Status SaveModel(const BailandoModel& model, const std::string& dir,
                       TensorDtype storage = TensorDtype::kF32);

}  // namespace bailando::model
