// Adam construction and learning-rate updates.
#include "core/train/adam.h"

namespace bailando::train {

std::unique_ptr<torch::optim::Adam> MakeAdam(const std::vector<torch::Tensor>& parameters,
                                             const OptimizerConfig& config) {
  return std::make_unique<torch::optim::Adam>(
      parameters, torch::optim::AdamOptions(config.lr)
                      .betas(std::make_tuple(config.betas[0], config.betas[1]))
                      .weight_decay(config.weight_decay));
}

void SetLearningRate(torch::optim::Adam& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  }
}

}  // namespace bailando::train
