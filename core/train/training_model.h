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
#include "core/train/progress.h"
#include "core/train/run_options.h"

namespace bailando::train {

// The model config of a stage. The VQ-VAE and GPT stages train CrossCondGPT2 (no critic_net);
// the actor-critic stage needs the file's critic_net (CrossCondGPT2AC). Fails when it is absent.
absl::StatusOr<model::ModelConfig> StageModelConfig(const model::ModelConfig& file_config,
                                                    bool with_critic);

// InitModel (the original's initialisation) with owned tensors.
absl::StatusOr<model::BailandoModel> NewTrainingModel(const model::ModelConfig& config,
                                                      uint64_t seed);
// LoadModel, then every tensor copied into owned memory and the file mapping released.
absl::StatusOr<model::BailandoModel> LoadTrainingModel(const std::string& dir);
// The same for a stage's input model; errors start with `what` ("train-gpt: the VQ-VAE model
// --vqvae") and the directory.
absl::StatusOr<model::BailandoModel> LoadStageInput(const std::string& dir,
                                                    const std::string& what);

// Copies every stored tensor of `to` whose name starts with `prefix` from `from` (same name and
// shape required; the message names the first mismatch). Returns the number copied.
absl::StatusOr<int64_t> CopyTensors(const model::BailandoModel& from, model::BailandoModel* to,
                                    const std::string& prefix);

// Parameters of modules, in registration order (deterministic, as optimizers need for resuming).
std::vector<torch::Tensor> Parameters(const torch::nn::Module& module);
std::vector<torch::Tensor> Parameters(const std::vector<const torch::nn::Module*>& modules);

// Fails with a message naming the first non-finite stored tensor.
absl::Status CheckFinite(const model::BailandoModel& model);

// The two ways a stage's loop ends, shared by the three trainers. `result` comes filled with
// total_steps and last_metrics; both set steps_done and seconds.
// --stop-after: reports the unfinished logging interval and notes how to resume (the caller has
// written the checkpoint).
StageResult StoppedAfter(int64_t step, int64_t samples, const MetricAccumulator& acc,
                         ProgressMeter& progress, StageResult result);
// The end: checks every tensor is finite, writes the final model into run.out_dir, notes it.
absl::StatusOr<StageResult> FinishStage(const model::BailandoModel& model, const RunOptions& run,
                                        int64_t step, ProgressMeter& progress, StageResult result);

// Bytes the model's weights take in a storage dtype (for size reports).
int64_t WeightBytes(const model::BailandoModel& model, model::TensorDtype storage);

}  // namespace bailando::train
