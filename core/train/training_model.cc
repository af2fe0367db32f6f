// Stage configs, owned-tensor models and tensor copies between stages.
#include "core/train/training_model.h"

#include <map>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/train/run_options.h"

namespace bailando::train {
namespace {

void OwnTensors(model::BailandoModel* model) {
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : model::StoredTensors(*model))
    tensor.set_data(tensor.detach().clone());
  model->weights_file.reset();
}

}  // namespace

absl::StatusOr<model::ModelConfig> StageModelConfig(const model::ModelConfig& file_config,
                                                    bool with_critic) {
  model::ModelConfig c = file_config;
  if (with_critic) {
    if (!c.gpt.critic_net) {
      return absl::InvalidArgumentError(
          "the config has no structure_generate.critic_net; actor-critic fine-tuning needs one "
          "(see configs/actor_critic.json)");
    }
    c.gpt.name = "CrossCondGPT2AC";
  } else {
    c.gpt.critic_net.reset();
    c.gpt.name = "CrossCondGPT2";
  }
  RETURN_IF_ERROR(c.Validate());
  return c;
}

absl::StatusOr<model::BailandoModel> NewTrainingModel(const model::ModelConfig& config,
                                                      uint64_t seed) {
  ASSIGN_OR_RETURN(model::BailandoModel m, model::InitModel(config, seed));
  OwnTensors(&m);
  return m;
}

absl::StatusOr<model::BailandoModel> LoadTrainingModel(const std::string& dir) {
  ASSIGN_OR_RETURN(model::BailandoModel m, model::LoadModel(dir));
  OwnTensors(&m);
  return m;
}

absl::StatusOr<int64_t> CopyTensors(const model::BailandoModel& from, model::BailandoModel* to,
                                    const std::string& prefix) {
  std::map<std::string, torch::Tensor> source;
  for (auto& [name, tensor] : model::StoredTensors(from)) source.emplace(name, tensor);
  torch::NoGradGuard no_grad;
  int64_t copied = 0;
  for (auto& [name, tensor] : model::StoredTensors(*to)) {
    if (!absl::StartsWith(name, prefix)) continue;
    auto it = source.find(name);
    if (it == source.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("the source model has no tensor '", name, "'"));
    }
    if (it->second.sizes() != tensor.sizes()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "tensor '", name, "' has shape ", c10::str(it->second.sizes()),
          " in the source model and ", c10::str(tensor.sizes()), " here: the configs differ"));
    }
    tensor.copy_(it->second);
    ++copied;
  }
  if (copied == 0)
    return absl::InvalidArgumentError(absl::StrCat("no tensor starts with '", prefix, "'"));
  return copied;
}

std::vector<torch::Tensor> Parameters(const torch::nn::Module& module) {
  return module.parameters(/*recurse=*/true);
}

std::vector<torch::Tensor> Parameters(const std::vector<const torch::nn::Module*>& modules) {
  std::vector<torch::Tensor> out;
  for (const torch::nn::Module* m : modules) {
    for (const torch::Tensor& p : m->parameters(/*recurse=*/true)) out.push_back(p);
  }
  return out;
}

absl::StatusOr<model::BailandoModel> LoadStageInput(const std::string& dir,
                                                    const std::string& what) {
  auto loaded = LoadTrainingModel(dir);
  if (!loaded.ok()) {
    return absl::Status(loaded.status().code(),
                        absl::StrCat(what, " ", dir, ": ", loaded.status().message()));
  }
  return loaded;
}

StageResult StoppedAfter(int64_t step, int64_t samples, const MetricAccumulator& acc,
                         ProgressMeter& progress, StageResult result) {
  if (acc.count() > 0) progress.Report(step, samples, acc.Average());  // the interval so far
  progress.Note(
      absl::StrCat("stopped after step ", step, " (checkpoint written; --resume continues)"));
  result.steps_done = step;
  result.seconds = progress.elapsed_seconds();
  return result;
}

absl::StatusOr<StageResult> FinishStage(const model::BailandoModel& model, const RunOptions& run,
                                        int64_t step, ProgressMeter& progress, StageResult result) {
  RETURN_IF_ERROR(CheckFinite(model));
  RETURN_IF_ERROR(model::SaveModel(model, run.out_dir, run.storage));
  progress.Note(absl::StrCat("done: ", step, " steps in ",
                             FormatDuration(progress.elapsed_seconds()), "; model in ",
                             run.out_dir));
  result.steps_done = step;
  result.finished = true;
  result.seconds = progress.elapsed_seconds();
  return result;
}

absl::Status CheckFinite(const model::BailandoModel& model) {
  torch::NoGradGuard no_grad;
  for (const auto& [name, tensor] : model::StoredTensors(model)) {
    if (!torch::isfinite(tensor).all().item<bool>()) {
      return absl::InternalError(
          absl::StrCat("training diverged: tensor '", name, "' has NaN or Inf values"));
    }
  }
  return absl::OkStatus();
}

void SetTrainingThreads(int threads) {
  if (threads > 0) torch::set_num_threads(threads);
}

int64_t WeightBytes(const model::BailandoModel& model, model::TensorDtype storage) {
  return model.num_parameters() * static_cast<int64_t>(model::TensorDtypeSize(storage));
}

}  // namespace bailando::train
