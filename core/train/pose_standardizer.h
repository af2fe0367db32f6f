// Per-channel standardisation of a VQ-VAE's poses during training, as a reparameterisation of its
// first encoder convolution and its output convolution: the encoder reads (x - mean) / std and the
// decoder's output is scaled back, y * std + mean, so the losses stay the original ones in metres.
// Raw relative joint positions are dominated by constant offsets (head 0.6 m above the pelvis,
// ankles 0.85 m below) with ~0.1 m of motion; without this the memory sits at the mean pose for
// hundreds of steps (measured on the synthetic corpus: 96 mm after 300 steps, 37 mm with it).
// Fold() writes the transform into the two convolutions, leaving the plain architecture: decoding
// is then exact, encoding too except for the code(s) whose window reaches the zero padding at a
// sequence's ends (the padding is 0 in raw instead of standardised units).
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/model/vqvae.h"

namespace bailando::train {

class PoseStandardizer {
 public:
  PoseStandardizer() = default;
  // poses: (T_i, C) tensors. Channels whose std is below 1e-4 (e.g. the zeroed root) keep mean 0,
  // std 1.
  static PoseStandardizer Fit(const std::vector<torch::Tensor>& poses);

  torch::Tensor Normalize(const torch::Tensor& x) const;    // (B, T, C) raw -> standardised
  torch::Tensor Denormalize(const torch::Tensor& y) const;  // (B, T, C) standardised -> raw

  // The conv layers the transform folds into (the first of encoders[0], decoders[0].out).
  static torch::nn::Conv1dImpl& FirstEncoderConv(model::VQVAEImpl& vq);
  static torch::nn::Conv1dImpl& OutputConv(model::VQVAEImpl& vq);
  // Rewrites both layers in place so that the raw-input model computes what the standardised one
  // did.
  void Fold(model::VQVAEImpl& vq) const;

  std::vector<std::pair<std::string, torch::Tensor>> State(const std::string& prefix) const;
  absl::Status Restore(const std::map<std::string, torch::Tensor>& tensors,
                       const std::string& prefix);

  const torch::Tensor& mean() const { return mean_; }
  const torch::Tensor& std() const { return std_; }

 private:
  torch::Tensor mean_, std_;  // (C)
};

}  // namespace bailando::train
