// The training side of one VQ-VAE codebook (the original's BottleneckBlock in training mode,
// models/bottleneck.py, from jukebox): nearest-code quantisation with a straight-through gradient,
// the commitment loss, and the exponential-moving-average codebook update in which codes whose
// running usage falls below a threshold are restarted at random encoder outputs of the batch.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/model/vqvae.h"

namespace bailando::train {

struct CodebookStats {
  double fit = 0;         // mean squared distance of the batch's vectors to their code
  double perplexity = 0;  // exp(entropy) of the batch's code histogram (nats): "effective codes"
  int64_t used = 0;       // codes used at least `threshold` times in this batch
  int64_t alive = 0;      // codes whose running usage is >= threshold (after the update)
  double dk = 0;          // RMS change of the codebook entries in this update
};

class EmaCodebook {
 public:
  // `block` (the model's BottleneckBlock) must outlive this object; its buffer k (K, E) is updated
  // in place. mu: EMA rate (l_mu, 0.99); threshold: running usage below which a code is restarted.
  EmaCodebook(model::BottleneckBlockImpl* block, double mu, double threshold = 1.0);

  struct Result {
    torch::Tensor codes;        // (B, T) int64, chosen with the codebook before this update
    torch::Tensor quantised;    // (B, E, T): x + sg[q - x], gradients pass straight to x
    torch::Tensor commit_loss;  // scalar: ||sg[q] - x||^2 / numel(x)
    CodebookStats stats;        // fit and perplexity always; used/alive/dk when updating
  };
  // x: (B, E, T) encoder output. With `update`, the first call initialises the codebook from random
  // batch vectors, and every call applies one EMA step. Uses the global LibTorch generator.
  Result Forward(const torch::Tensor& x, bool update);

  bool initialised() const { return initialised_; }
  // The running sums (K, E) and counts (K) and the initialised flag, for checkpoints.
  std::vector<std::pair<std::string, torch::Tensor>> State(const std::string& prefix) const;
  absl::Status RestoreState(const std::map<std::string, torch::Tensor>& tensors,
                            const std::string& prefix);

 private:
  // Rows of x repeated (with N(0, (0.01/sqrt(E))^2) noise) until there are at least K.
  torch::Tensor Tile(const torch::Tensor& x) const;
  torch::Tensor RandomRows(const torch::Tensor& x) const;  // K rows of Tile(x) in random order

  model::BottleneckBlockImpl* block_;
  double mu_, threshold_;
  int64_t k_bins_, emb_width_;
  bool initialised_ = false;
  torch::Tensor k_sum_;   // (K, E) running sum of the vectors assigned to each code
  torch::Tensor k_elem_;  // (K) running count
};

}  // namespace bailando::train
