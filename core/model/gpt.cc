// CrossCondGPT2 modules; arithmetic mirrors the original's forward so logits match it.
#include "core/model/gpt.h"

#include <cmath>
#include <limits>

#include "core/model/layers.h"

namespace bailando::model {
namespace {

namespace nn = torch::nn;

nn::Sequential MakeBlocks(const GptPartConfig& config) {
  nn::Sequential blocks;
  for (int i = 0; i < config.n_layer; ++i) blocks->push_back(Block(config));
  return blocks;
}

}  // namespace

CausalCrossConditionalSelfAttentionImpl::CausalCrossConditionalSelfAttentionImpl(
    const GptPartConfig& config)
    : n_head(config.n_head) {
  const int64_t c = config.n_embd;
  key = register_module("key", MakeLinear(nn::LinearOptions(c, c)));
  query = register_module("query", MakeLinear(nn::LinearOptions(c, c)));
  value = register_module("value", MakeLinear(nn::LinearOptions(c, c)));
  attn_drop = register_module("attn_drop", nn::Dropout(config.attn_pdrop));
  resid_drop = register_module("resid_drop", nn::Dropout(config.resid_pdrop));
  proj = register_module("proj", MakeLinear(nn::LinearOptions(c, c)));
  mask = register_buffer("mask", torch::tril(torch::ones({config.block_size, config.block_size}))
                                     .view({1, 1, config.block_size, config.block_size}));
}

torch::Tensor CausalCrossConditionalSelfAttentionImpl::forward(const torch::Tensor& x) {
  const int64_t b = x.size(0), tokens = x.size(1), c = x.size(2), hd = c / n_head;
  torch::Tensor k =
      key->forward(x).view({b, tokens, n_head, hd}).transpose(1, 2);  // (B, nh, 3t, hd)
  torch::Tensor q = query->forward(x).view({b, tokens, n_head, hd}).transpose(1, 2);
  torch::Tensor v = value->forward(x).view({b, tokens, n_head, hd}).transpose(1, 2);
  const int64_t t = tokens / 3;
  torch::Tensor att =
      torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(hd)));
  torch::Tensor visible = mask.narrow(2, 0, t).narrow(3, 0, t).repeat({1, 1, 3, 3});
  att = att.masked_fill(visible == 0, -std::numeric_limits<float>::infinity());
  att = attn_drop->forward(torch::softmax(att, -1));
  torch::Tensor y = torch::matmul(att, v).transpose(1, 2).contiguous().view({b, tokens, c});
  return resid_drop->forward(proj->forward(y));
}

BlockImpl::BlockImpl(const GptPartConfig& config) {
  const int64_t c = config.n_embd;
  ln1 = register_module("ln1", nn::LayerNorm(nn::LayerNormOptions({c})));
  ln2 = register_module("ln2", nn::LayerNorm(nn::LayerNormOptions({c})));
  attn = register_module("attn", CausalCrossConditionalSelfAttention(config));
  mlp = register_module("mlp", nn::Sequential(MakeLinear(nn::LinearOptions(c, 4 * c)), nn::GELU(),
                                              MakeLinear(nn::LinearOptions(4 * c, c)),
                                              nn::Dropout(config.resid_pdrop)));
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = x + attn->forward(ln1->forward(x));
  return h + mlp->forward(ln2->forward(h));
}

CrossCondGPTBaseImpl::CrossCondGPTBaseImpl(const GptPartConfig& config)
    : block_size(config.block_size) {
  const int64_t c = config.n_embd;
  tok_emb_up =
      register_module("tok_emb_up", MakeEmbedding(nn::EmbeddingOptions(config.vocab_size_up, c)));
  tok_emb_down = register_module("tok_emb_down",
                                 MakeEmbedding(nn::EmbeddingOptions(config.vocab_size_down, c)));
  pos_emb = register_parameter("pos_emb", torch::zeros({1, 3 * config.block_size, c}));
  cond_emb = register_module("cond_emb", MakeLinear(nn::LinearOptions(config.n_music, c)));
  drop = register_module("drop", nn::Dropout(config.embd_pdrop));
  blocks = register_module("blocks", MakeBlocks(config));
}

torch::Tensor CrossCondGPTBaseImpl::forward(const torch::Tensor& idx_up,
                                            const torch::Tensor& idx_down,
                                            const torch::Tensor& cond) {
  const int64_t t = idx_up.size(1);
  TORCH_CHECK(t <= block_size && idx_down.size(1) == t && cond.size(1) == t,
              "CrossCondGPTBase: window of ", t, " steps (block size ", block_size, ")");
  torch::Tensor tokens = torch::cat(
      {cond_emb->forward(cond), tok_emb_up->forward(idx_up), tok_emb_down->forward(idx_down)}, 1);
  torch::Tensor positions = torch::cat({pos_emb.narrow(1, 0, t), pos_emb.narrow(1, block_size, t),
                                        pos_emb.narrow(1, 2 * block_size, t)},
                                       1);
  return blocks->forward(drop->forward(tokens + positions));
}

CrossCondGPTHeadImpl::CrossCondGPTHeadImpl(const GptPartConfig& config) {
  const int64_t c = config.n_embd;
  blocks = register_module("blocks", MakeBlocks(config));
  ln_f = register_module("ln_f", nn::LayerNorm(nn::LayerNormOptions({c})));
  head_up = register_module("head_up",
                            MakeLinear(nn::LinearOptions(c, config.vocab_size_up).bias(false)));
  head_down = register_module("head_down",
                              MakeLinear(nn::LinearOptions(c, config.vocab_size_down).bias(false)));
}

HeadOutput CrossCondGPTHeadImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = ln_f->forward(blocks->forward(x));
  const int64_t t = h.size(1) / 3;
  return {head_up->forward(h.narrow(1, t, t)), head_down->forward(h.narrow(1, 2 * t, t))};
}

CrossCondGPT2Impl::CrossCondGPT2Impl(const GptConfig& config) : config_(config) {
  gpt_base = register_module("gpt_base", CrossCondGPTBase(config.base));
  gpt_head = register_module("gpt_head", CrossCondGPTHead(config.head));
  if (config.critic_net)
    critic_net = register_module("critic_net", CrossCondGPTHead(*config.critic_net));
}

HeadOutput CrossCondGPT2Impl::forward(const torch::Tensor& idx_up, const torch::Tensor& idx_down,
                                      const torch::Tensor& cond) {
  return gpt_head->forward(gpt_base->forward(idx_up, idx_down, cond));
}

torch::Tensor CrossCondGPT2Impl::Critic(const torch::Tensor& idx_up, const torch::Tensor& idx_down,
                                        const torch::Tensor& cond) {
  TORCH_CHECK(has_critic(), "Critic: this GPT has no critic_net (not CrossCondGPT2AC)");
  HeadOutput values = critic_net->forward(gpt_base->forward(idx_up, idx_down, cond));
  return values.up + values.down;
}

void InitGptWeightsLikeOriginal(CrossCondGPT2Impl& gpt) {
  torch::NoGradGuard no_grad;
  for (auto& module : gpt.modules(/*include_self=*/false)) {
    if (auto* linear = module->as<nn::Linear>()) {
      linear->weight.normal_(0.0, 0.02);
      if (linear->bias.defined()) linear->bias.zero_();
    } else if (auto* embedding = module->as<nn::Embedding>()) {
      embedding->weight.normal_(0.0, 0.02);
    } else if (auto* norm = module->as<nn::LayerNorm>()) {
      norm->weight.fill_(1.0);
      norm->bias.zero_();
    }
  }
  gpt.gpt_base->pos_emb.zero_();
}

}  // namespace bailando::model
