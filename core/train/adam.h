// Adam as the original configures it (torch.optim.Adam with the YAML's lr, betas, weight decay)
// plus the MultiStepLR schedule applied per iteration.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "core/train/train_config.h"

namespace bailando::train {

std::unique_ptr<torch::optim::Adam> MakeAdam(const std::vector<torch::Tensor>& parameters,
                                             const OptimizerConfig& config);

// Sets every parameter group's learning rate.
void SetLearningRate(torch::optim::Adam& optimizer, double lr);

}  // namespace bailando::train
