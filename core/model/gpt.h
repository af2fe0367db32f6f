// The choreographer: CrossCondGPT2 (`gpt_base`, `gpt_head`) and the actor-critic variant's
// `critic_net`, as LibTorch modules whose parameter names equal the original state_dict keys
// (lisiyao21/Bailando models/cross_cond_gpt2.py, cross_cond_gpt2_ac.py). This is the plain
// full-window forward used for training and as the reference; incremental, batched inference is
// in gpt_step_engine.h.
#pragma once

#include <torch/torch.h>

#include "core/model/model_config.h"

namespace bailando::model {

// Multi-head self-attention with the cross-conditional causal mask: a token at time i of any of
// the three streams (music, up, down) sees the tokens at times <= i of all three.
class CausalCrossConditionalSelfAttentionImpl : public torch::nn::Module {
 public:
  explicit CausalCrossConditionalSelfAttentionImpl(const GptPartConfig& config);
  torch::Tensor forward(const torch::Tensor& x);  // (B, 3t, C) -> (B, 3t, C)

  torch::nn::Linear key{nullptr}, query{nullptr}, value{nullptr}, proj{nullptr};
  torch::nn::Dropout attn_drop{nullptr}, resid_drop{nullptr};
  torch::Tensor mask;  // buffer (1, 1, block, block) = tril(ones): kept for state_dict parity
  int64_t n_head;
};
TORCH_MODULE(CausalCrossConditionalSelfAttention);

// Pre-LayerNorm transformer block: x + attn(ln1(x)), then x + mlp(ln2(x)).
class BlockImpl : public torch::nn::Module {
 public:
  explicit BlockImpl(const GptPartConfig& config);
  torch::Tensor forward(const torch::Tensor& x);  // (B, 3t, C) -> (B, 3t, C)

  torch::nn::LayerNorm ln1{nullptr}, ln2{nullptr};
  CausalCrossConditionalSelfAttention attn{nullptr};
  torch::nn::Sequential mlp{nullptr};  // 0 Linear(C, 4C), 1 GELU (erf), 2 Linear(4C, C), 3 Dropout
};
TORCH_MODULE(Block);

class CrossCondGPTBaseImpl : public torch::nn::Module {
 public:
  explicit CrossCondGPTBaseImpl(const GptPartConfig& config);
  // codes (B, t) int64 per half, cond (B, t, n_music) float -> features (B, 3t, C) ordered
  // [music 0..t-1 | up 0..t-1 | down 0..t-1].
  torch::Tensor forward(const torch::Tensor& idx_up, const torch::Tensor& idx_down,
                        const torch::Tensor& cond);

  torch::nn::Embedding tok_emb_up{nullptr}, tok_emb_down{nullptr};
  torch::Tensor pos_emb;  // (1, 3 * block, C): streams at offsets 0, block, 2 * block
  torch::nn::Linear cond_emb{nullptr};
  torch::nn::Dropout drop{nullptr};
  torch::nn::Sequential blocks{nullptr};
  int64_t block_size;
};
TORCH_MODULE(CrossCondGPTBase);

struct HeadOutput {
  torch::Tensor up;    // (B, t, vocab_size_up) logits (or values for the critic)
  torch::Tensor down;  // (B, t, vocab_size_down)
};

class CrossCondGPTHeadImpl : public torch::nn::Module {
 public:
  explicit CrossCondGPTHeadImpl(const GptPartConfig& config);
  HeadOutput forward(const torch::Tensor& x);  // (B, 3t, C) -> heads on the up / down streams

  torch::nn::Sequential blocks{nullptr};
  torch::nn::LayerNorm ln_f{nullptr};
  torch::nn::Linear head_up{nullptr}, head_down{nullptr};  // no bias
};
TORCH_MODULE(CrossCondGPTHead);

class CrossCondGPT2Impl : public torch::nn::Module {
 public:
  explicit CrossCondGPT2Impl(const GptConfig& config);

  // The original forward without targets: logits for every window position.
  // codes (B, t) int64 per half (t <= block_size), cond (B, t, n_music) -> (B, t, K) per half.
  HeadOutput forward(const torch::Tensor& idx_up, const torch::Tensor& idx_down,
                     const torch::Tensor& cond);
  // The actor-critic variant's critic(): critic_net on gpt_base features, value = up + down.
  // Same inputs -> (B, t, 1). Requires has_critic().
  torch::Tensor Critic(const torch::Tensor& idx_up, const torch::Tensor& idx_down,
                       const torch::Tensor& cond);

  bool has_critic() const { return !critic_net.is_empty(); }
  const GptConfig& config() const { return config_; }

  CrossCondGPTBase gpt_base{nullptr};
  CrossCondGPTHead gpt_head{nullptr};
  CrossCondGPTHead critic_net{nullptr};  // registered only for CrossCondGPT2AC

 private:
  GptConfig config_;
};
TORCH_MODULE(CrossCondGPT2);

// The original's _init_weights, applied to a whole GPT: Linear/Embedding weights N(0, 0.02),
// Linear biases 0, LayerNorm weight 1 / bias 0; pos_emb stays zero (as the original leaves it).
// Uses the global LibTorch generator (seed it first).
void InitGptWeightsLikeOriginal(CrossCondGPT2Impl& gpt);

}  // namespace bailando::model
