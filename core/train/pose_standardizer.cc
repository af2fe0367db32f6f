// Fitting, applying and folding the per-channel pose standardisation.
#include "core/train/pose_standardizer.h"

#include "absl/strings/str_cat.h"

namespace bailando::train {

PoseStandardizer PoseStandardizer::Fit(const std::vector<torch::Tensor>& poses) {
  torch::NoGradGuard no_grad;
  torch::Tensor all = torch::cat(poses, 0).to(torch::kDouble);  // (sum T, C)
  PoseStandardizer s;
  torch::Tensor mean = all.mean(0);
  torch::Tensor std = all.std(0, /*unbiased=*/false);
  torch::Tensor flat = std < 1e-4;
  s.mean_ = torch::where(flat, torch::zeros_like(mean), mean).to(torch::kFloat);
  s.std_ = torch::where(flat, torch::ones_like(std), std).to(torch::kFloat);
  return s;
}

torch::Tensor PoseStandardizer::Normalize(const torch::Tensor& x) const {
  return (x - mean_) / std_;
}

torch::Tensor PoseStandardizer::Denormalize(const torch::Tensor& y) const {
  return y * std_ + mean_;
}

torch::nn::Conv1dImpl& PoseStandardizer::FirstEncoderConv(model::VQVAEImpl& vq) {
  auto* block =
      vq.encoders[0]->as<model::Encoder>()->level_blocks[0]->as<model::EncoderConvBlock>();
  auto* first = block->model->ptr(0)->as<model::TensorSequentialImpl>();
  return *first->ptr(0)->as<torch::nn::Conv1dImpl>();
}

torch::nn::Conv1dImpl& PoseStandardizer::OutputConv(model::VQVAEImpl& vq) {
  return *vq.decoders[0]->as<model::Decoder>()->out;
}

void PoseStandardizer::Fold(model::VQVAEImpl& vq) const {
  torch::NoGradGuard no_grad;
  // Encoder: W x_n + b = (W / s) x + (b - sum_{c,k} W[:, c, k] m_c / s_c). Weight (out, C, k).
  torch::nn::Conv1dImpl& enc = FirstEncoderConv(vq);
  torch::Tensor w = enc.weight.to(torch::kDouble);
  torch::Tensor s = std_.to(torch::kDouble).view({1, -1, 1}),
                m = mean_.to(torch::kDouble).view({1, -1, 1});
  torch::Tensor bias_shift = (w * m / s).sum({1, 2});
  enc.bias.copy_((enc.bias.to(torch::kDouble) - bias_shift).to(torch::kFloat));
  enc.weight.copy_((w / s).to(torch::kFloat));
  // Decoder output: y = (W h + b) * s + m, per output channel c. Weight (C, in, k).
  torch::nn::Conv1dImpl& out = OutputConv(vq);
  torch::Tensor so = std_.to(torch::kDouble), mo = mean_.to(torch::kDouble);
  out.weight.copy_((out.weight.to(torch::kDouble) * so.view({-1, 1, 1})).to(torch::kFloat));
  out.bias.copy_((out.bias.to(torch::kDouble) * so + mo).to(torch::kFloat));
}

std::vector<std::pair<std::string, torch::Tensor>> PoseStandardizer::State(
    const std::string& prefix) const {
  return {{prefix + "mean", mean_}, {prefix + "std", std_}};
}

absl::Status PoseStandardizer::Restore(const std::map<std::string, torch::Tensor>& tensors,
                                       const std::string& prefix) {
  auto m = tensors.find(prefix + "mean"), s = tensors.find(prefix + "std");
  if (m == tensors.end() || s == tensors.end()) {
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: no ", prefix, "mean / std"));
  }
  mean_ = m->second.to(torch::kFloat).clone();
  std_ = s->second.to(torch::kFloat).clone();
  return absl::OkStatus();
}

}  // namespace bailando::train
