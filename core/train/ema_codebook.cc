// EMA codebook: quantise, commitment loss, running means, dead-code restarts.
#include "core/train/ema_codebook.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace bailando::train {

EmaCodebook::EmaCodebook(model::BottleneckBlockImpl* block, double mu, double threshold)
    : block_(block),
      mu_(mu),
      threshold_(threshold),
      k_bins_(block->k_bins),
      emb_width_(block->emb_width) {}

torch::Tensor EmaCodebook::Tile(const torch::Tensor& x) const {
  const int64_t d = x.size(0);
  if (d >= k_bins_) return x;
  const int64_t repeats = (k_bins_ + d - 1) / d;
  const double std = 0.01 / std::sqrt(static_cast<double>(emb_width_));
  torch::Tensor y = x.repeat({repeats, 1});
  return y + torch::randn_like(y) * std;
}

torch::Tensor EmaCodebook::RandomRows(const torch::Tensor& x) const {
  torch::Tensor y = Tile(x);
  return y.index_select(0, torch::randperm(y.size(0), torch::kLong).narrow(0, 0, k_bins_));
}

EmaCodebook::Result EmaCodebook::Forward(const torch::Tensor& x, bool update) {
  const int64_t n = x.size(0), e = x.size(1), t = x.size(2);
  TORCH_CHECK(e == emb_width_, "EmaCodebook: input width ", e, ", codebook width ", emb_width_);
  torch::Tensor flat = x.permute({0, 2, 1}).reshape({n * t, e});  // (M, E)
  Result result;
  torch::Tensor quantised_flat;
  {
    torch::NoGradGuard no_grad;
    torch::Tensor data = flat.detach();
    if (update && !initialised_) {
      block_->k.copy_(RandomRows(data));
      k_sum_ = block_->k.clone();
      k_elem_ = torch::ones({k_bins_});
      initialised_ = true;
    }
    torch::Tensor k_w = block_->k.t();  // (E, K)
    torch::Tensor distance = data.pow(2).sum(-1, /*keepdim=*/true) - 2 * torch::matmul(data, k_w) +
                             k_w.pow(2).sum(0, /*keepdim=*/true);
    auto [min_distance, codes] = distance.min(-1);
    result.stats.fit = min_distance.mean().item<double>();
    quantised_flat = torch::embedding(block_->k, codes).clone();  // values before the update
    result.codes = codes.view({n, t});

    const int64_t m = data.size(0);
    torch::Tensor onehot = torch::zeros({k_bins_, m}).scatter_(0, codes.view({1, m}), 1.0);
    torch::Tensor batch_elem = onehot.sum(-1);  // (K)
    torch::Tensor prob = batch_elem / batch_elem.sum();
    result.stats.perplexity = std::exp(-(prob * torch::log(prob + 1e-8)).sum().item<double>());
    result.stats.used = (batch_elem >= threshold_).sum().item<int64_t>();
    if (update) {
      torch::Tensor batch_sum = torch::matmul(onehot, data);  // (K, E)
      torch::Tensor k_rand = RandomRows(data);
      k_sum_ = mu_ * k_sum_ + (1.0 - mu_) * batch_sum;
      k_elem_ = mu_ * k_elem_ + (1.0 - mu_) * batch_elem;
      torch::Tensor usage = (k_elem_.view({k_bins_, 1}) >= threshold_).to(torch::kFloat);
      torch::Tensor new_k = usage * (k_sum_ / k_elem_.view({k_bins_, 1})) + (1.0 - usage) * k_rand;
      result.stats.dk =
          (torch::norm(new_k - block_->k) / std::sqrt(static_cast<double>(k_bins_ * emb_width_)))
              .item<double>();
      result.stats.alive = static_cast<int64_t>(usage.sum().item<double>());
      block_->k.copy_(new_k);
    } else {
      result.stats.alive = initialised_ ? (k_elem_ >= threshold_).sum().item<int64_t>() : 0;
    }
  }
  result.commit_loss = (quantised_flat - flat).pow(2).sum() / static_cast<double>(flat.numel());
  torch::Tensor passthrough = flat + (quantised_flat - flat).detach();
  result.quantised = passthrough.view({n, t, e}).permute({0, 2, 1});
  return result;
}

std::vector<std::pair<std::string, torch::Tensor>> EmaCodebook::State(
    const std::string& prefix) const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  out.emplace_back(prefix + "initialised", torch::full({1}, initialised_ ? 1.0f : 0.0f));
  if (initialised_) {
    out.emplace_back(prefix + "k_sum", k_sum_);
    out.emplace_back(prefix + "k_elem", k_elem_);
  }
  return out;
}

absl::Status EmaCodebook::RestoreState(const std::map<std::string, torch::Tensor>& tensors,
                                       const std::string& prefix) {
  auto flag = tensors.find(prefix + "initialised");
  if (flag == tensors.end())
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: no ", prefix, "initialised"));
  initialised_ = flag->second.item<float>() != 0.0f;
  if (!initialised_) return absl::OkStatus();
  auto sum = tensors.find(prefix + "k_sum");
  auto elem = tensors.find(prefix + "k_elem");
  if (sum == tensors.end() || elem == tensors.end()) {
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: no ", prefix, "k_sum / k_elem"));
  }
  if (sum->second.sizes() != torch::IntArrayRef({k_bins_, emb_width_}) ||
      elem->second.sizes() != torch::IntArrayRef({k_bins_})) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint: ", prefix, "k_sum / k_elem have the wrong shape"));
  }
  k_sum_ = sum->second.to(torch::kFloat).clone();
  k_elem_ = elem->second.to(torch::kFloat).clone();
  return absl::OkStatus();
}

}  // namespace bailando::train
