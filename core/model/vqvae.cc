// SepVQVAER modules: construction mirrors the original's module tree so that parameter names and
// shapes equal its state_dict; forward passes mirror its arithmetic so that codes are identical.
#include "core/model/vqvae.h"

#include <algorithm>
#include <cmath>

#include "core/model/layers.h"

namespace bailando::model {
namespace {

namespace nn = torch::nn;

nn::Conv1d Conv(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding,
                int64_t dilation = 1) {
  return MakeConv1d(
      nn::Conv1dOptions(in, out, kernel).stride(stride).padding(padding).dilation(dilation));
}

int64_t FloorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int64_t CeilDiv(int64_t a, int64_t b) { return -FloorDiv(-a, b); }

torch::Tensor SelectJoints(const torch::Tensor& pose, const int* joints, int count) {
  // (B, T, 72) -> (B, T, 3 * count), joints in the given order.
  const int64_t b = pose.size(0), t = pose.size(1);
  auto index = torch::tensor(std::vector<int64_t>(joints, joints + count), torch::kLong);
  return pose.view({b, t, kNumJoints, 3}).index_select(2, index).reshape({b, t, 3 * count});
}

}  // namespace

ResConv1DBlockImpl::ResConv1DBlockImpl(int64_t n_in, int64_t n_state, int64_t dilation)
    : dilation_(dilation) {
  model = register_module(
      "model", nn::Sequential(nn::ReLU(), Conv(n_in, n_state, 3, 1, dilation, dilation), nn::ReLU(),
                              Conv(n_state, n_in, 1, 1, 0)));
}

torch::Tensor ResConv1DBlockImpl::forward(const torch::Tensor& x) { return x + model->forward(x); }

Resnet1DImpl::Resnet1DImpl(int64_t n_in, int depth, double m_conv, int dilation_growth_rate,
                           std::optional<int> dilation_cycle, bool reverse_dilation) {
  std::vector<ResConv1DBlock> blocks;
  const int64_t n_state = static_cast<int64_t>(m_conv * static_cast<double>(n_in));
  for (int d = 0; d < depth; ++d) {
    int exponent = dilation_cycle ? d % *dilation_cycle : d;
    int64_t dilation = 1;
    for (int i = 0; i < exponent; ++i) dilation *= dilation_growth_rate;
    blocks.push_back(ResConv1DBlock(n_in, n_state, dilation));
  }
  if (reverse_dilation) std::reverse(blocks.begin(), blocks.end());
  model = register_module("model", nn::Sequential());
  for (auto& block : blocks) model->push_back(block);
}

torch::Tensor Resnet1DImpl::forward(const torch::Tensor& x) { return model->forward(x); }

std::vector<int64_t> Resnet1DImpl::dilations() const {
  std::vector<int64_t> out;
  for (const auto& child : model->children())
    out.push_back(child->as<ResConv1DBlock>()->dilation());
  return out;
}

EncoderConvBlockImpl::EncoderConvBlockImpl(int64_t input_emb_width, int64_t output_emb_width,
                                           int down_t, int stride_t, const ConvBlockOptions& o) {
  const int64_t filter = stride_t * 2, pad = stride_t / 2;
  model = register_module("model", nn::Sequential());
  for (int i = 0; i < down_t; ++i) {
    model->push_back(
        TensorSequential(Conv(i == 0 ? input_emb_width : o.width, o.width, filter, stride_t, pad),
                         Resnet1D(o.width, o.depth, o.m_conv, o.dilation_growth_rate,
                                  o.dilation_cycle, /*reverse_dilation=*/false)));
  }
  model->push_back(Conv(o.width, output_emb_width, 3, 1, 1));
}

torch::Tensor EncoderConvBlockImpl::forward(const torch::Tensor& x) { return model->forward(x); }

DecoderConvBlockImpl::DecoderConvBlockImpl(int64_t input_emb_width, int64_t output_emb_width,
                                           int down_t, int stride_t, const ConvBlockOptions& o) {
  const int64_t filter = stride_t * 2, pad = stride_t / 2;
  model = register_module("model", nn::Sequential());
  model->push_back(Conv(output_emb_width, o.width, 3, 1, 1));
  for (int i = 0; i < down_t; ++i) {
    const int64_t out_channels = i == down_t - 1 ? input_emb_width : o.width;
    model->push_back(TensorSequential(
        Resnet1D(o.width, o.depth, o.m_conv, o.dilation_growth_rate, o.dilation_cycle,
                 o.reverse_decoder_dilation),
        MakeConvTranspose1d(nn::ConvTranspose1dOptions(o.width, out_channels, filter)
                                .stride(stride_t)
                                .padding(pad))));
  }
}

torch::Tensor DecoderConvBlockImpl::forward(const torch::Tensor& x) { return model->forward(x); }

EncoderImpl::EncoderImpl(int64_t input_emb_width, int64_t output_emb_width, int levels,
                         const std::vector<int>& downs_t, const std::vector<int>& strides_t,
                         const ConvBlockOptions& options) {
  level_blocks = register_module("level_blocks", nn::ModuleList());
  for (int level = 0; level < levels; ++level) {
    level_blocks->push_back(EncoderConvBlock(level == 0 ? input_emb_width : output_emb_width,
                                             output_emb_width, downs_t[level], strides_t[level],
                                             options));
  }
}

std::vector<torch::Tensor> EncoderImpl::forward(const torch::Tensor& x) {
  std::vector<torch::Tensor> xs;
  torch::Tensor h = x;
  for (size_t level = 0; level < level_blocks->size(); ++level) {
    h = level_blocks[level]->as<EncoderConvBlock>()->forward(h);
    xs.push_back(h);
  }
  return xs;
}

DecoderImpl::DecoderImpl(int64_t input_emb_width, int64_t output_emb_width, int levels,
                         const std::vector<int>& downs_t, const std::vector<int>& strides_t,
                         const ConvBlockOptions& options) {
  level_blocks = register_module("level_blocks", nn::ModuleList());
  for (int level = 0; level < levels; ++level) {
    level_blocks->push_back(DecoderConvBlock(output_emb_width, output_emb_width, downs_t[level],
                                             strides_t[level], options));
  }
  out = register_module("out", Conv(output_emb_width, input_emb_width, 3, 1, 1));
}

torch::Tensor DecoderImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = x;
  for (int64_t level = static_cast<int64_t>(level_blocks->size()) - 1; level >= 0; --level) {
    h = level_blocks[level]->as<DecoderConvBlock>()->forward(h);
  }
  return out->forward(h);
}

BottleneckBlockImpl::BottleneckBlockImpl(int64_t k_bins_, int64_t emb_width_)
    : k_bins(k_bins_), emb_width(emb_width_) {
  k = register_buffer("k", torch::zeros({k_bins, emb_width}));
}

torch::Tensor BottleneckBlockImpl::Encode(const torch::Tensor& x) {
  const int64_t n = x.size(0), t = x.size(2);
  torch::Tensor flat = x.permute({0, 2, 1}).contiguous().view({-1, x.size(1)});  // (N*T, E)
  torch::Tensor k_w = k.t();                                                     // (E, K)
  // Same expression (and evaluation order) as the original's quantise(), so ties resolve alike.
  torch::Tensor distance = flat.pow(2).sum(-1, /*keepdim=*/true) - 2 * torch::matmul(flat, k_w) +
                           k_w.pow(2).sum(0, /*keepdim=*/true);
  return std::get<1>(distance.min(-1)).view({n, t});
}

torch::Tensor BottleneckBlockImpl::Decode(const torch::Tensor& codes) {
  const int64_t n = codes.size(0), t = codes.size(1);
  return torch::embedding(k, codes).view({n, t, emb_width}).permute({0, 2, 1}).contiguous();
}

BottleneckImpl::BottleneckImpl(int64_t l_bins, int64_t emb_width, int levels) {
  level_blocks = register_module("level_blocks", nn::ModuleList());
  for (int level = 0; level < levels; ++level)
    level_blocks->push_back(BottleneckBlock(l_bins, emb_width));
}

VQVAEImpl::VQVAEImpl(const VqvaeConfig& config, int64_t input_dim, bool with_root_decoder)
    : config_(config) {
  encoders = register_module("encoders", nn::ModuleList());
  decoders = register_module("decoders", nn::ModuleList());
  decoders_root = register_module("decoders_root", nn::ModuleList());
  for (int level = 0; level < config.levels; ++level) {
    ConvBlockOptions o;
    o.width = static_cast<int64_t>(config.width) * config.hvqvae_multipliers[level];
    o.depth = config.depth * config.hvqvae_multipliers[level];
    o.m_conv = config.m_conv;
    o.dilation_growth_rate = config.dilation_growth_rate;
    o.dilation_cycle = config.dilation_cycle;
    o.reverse_decoder_dilation = config.vqvae_reverse_decoder_dilation;
    std::vector<int> downs(config.downs_t.begin(), config.downs_t.begin() + level + 1);
    std::vector<int> strides(config.strides_t.begin(), config.strides_t.begin() + level + 1);
    encoders->push_back(Encoder(input_dim, config.emb_width, level + 1, downs, strides, o));
    decoders->push_back(Decoder(input_dim, config.emb_width, level + 1, downs, strides, o));
    if (with_root_decoder) {
      decoders_root->push_back(
          Decoder(config.joint_channel, config.emb_width, level + 1, downs, strides, o));
    }
  }
  bottleneck =
      register_module("bottleneck", Bottleneck(config.l_bins, config.emb_width, config.levels));
}

torch::Tensor VQVAEImpl::EncodeLatent(const torch::Tensor& x) {
  return encoders[0]->as<Encoder>()->forward(x.permute({0, 2, 1}).to(torch::kFloat)).back();
}

torch::Tensor VQVAEImpl::Encode(const torch::Tensor& x) {
  return bottleneck->level(0)->Encode(EncodeLatent(x));
}

torch::Tensor VQVAEImpl::DecodeLatent(const torch::Tensor& latent) {
  torch::Tensor out = decoders[0]->as<Decoder>()->forward(latent).permute({0, 2, 1});  // (B, T, C)
  if (has_root_decoder()) {
    torch::Tensor velocity =
        decoders_root[0]->as<Decoder>()->forward(latent).permute({0, 2, 1});  // (B, T, 3)
    out = out.contiguous();
    out.narrow(2, 0, velocity.size(2)).copy_(velocity);
  }
  return out;
}

torch::Tensor VQVAEImpl::Decode(const torch::Tensor& codes) {
  return DecodeLatent(bottleneck->level(0)->Decode(codes));
}

SepVQVAERImpl::SepVQVAERImpl(const VqvaeConfig& up_half, const VqvaeConfig& down_half) {
  vqvae_up = register_module(
      "vqvae_up", VQVAE(up_half, 15 * up_half.joint_channel, /*with_root_decoder=*/false));
  vqvae_down = register_module(
      "vqvae_down", VQVAE(down_half, 9 * down_half.joint_channel, /*with_root_decoder=*/true));
}

std::pair<torch::Tensor, torch::Tensor> SepVQVAERImpl::Encode(const torch::Tensor& pose) {
  torch::Tensor up = SelectJoints(pose, kUpperBodyJoints.data(), kUpperBodyJoints.size());
  torch::Tensor down = SelectJoints(pose, kLowerBodyJoints.data(), kLowerBodyJoints.size()).clone();
  down.narrow(2, 0, vqvae_down->config().joint_channel).zero_();
  return {vqvae_up->Encode(up), vqvae_down->Encode(down)};
}

torch::Tensor SepVQVAERImpl::Decode(const torch::Tensor& codes_up,
                                    const torch::Tensor& codes_down) {
  torch::Tensor up = vqvae_up->Decode(codes_up);        // (B, T, 45)
  torch::Tensor down = vqvae_down->Decode(codes_down);  // (B, T, 27), channels 0..2 = root velocity
  const int64_t b = up.size(0), t = up.size(1);
  torch::Tensor pose = torch::zeros({b, t, kNumJoints, 3}, up.options());
  pose.index_copy_(
      2,
      torch::tensor(std::vector<int64_t>(kUpperBodyJoints.begin(), kUpperBodyJoints.end()),
                    torch::kLong),
      up.reshape({b, t, 15, 3}));
  pose.index_copy_(
      2,
      torch::tensor(std::vector<int64_t>(kLowerBodyJoints.begin(), kLowerBodyJoints.end()),
                    torch::kLong),
      down.reshape({b, t, 9, 3}));
  return pose.view({b, t, kPoseChannels});
}

int64_t DecoderContextCodes(const VqvaeConfig& config) {
  // Walk the level-0 decoder backwards from the frames of code c, widening the interval of
  // positions each layer reads (zero padding makes the dependence shift-invariant by one code).
  const int64_t stride = config.strides_t[0], down_t = config.downs_t[0];
  const int64_t fpc = config.frames_per_code();
  const int64_t c = 1 << 20;  // any code far from 0, so that floor/ceil see positive numbers
  int64_t lo = c * fpc, hi = c * fpc + fpc - 1;
  auto conv = [&](int64_t kernel, int64_t pad, int64_t dilation) {
    lo = lo - pad;
    hi = hi - pad + dilation * (kernel - 1);
  };
  conv(3, 1, 1);  // Decoder.out
  // Level blocks run [Resnet1D -> ConvTranspose1d] down_t times after the input conv; walk back.
  const int64_t filter = 2 * stride, pad = stride / 2;
  ConvBlockOptions o;
  o.depth = config.depth * config.hvqvae_multipliers[0];
  for (int64_t i = 0; i < down_t; ++i) {
    // ConvTranspose1d: output o = in * s - pad + k for k in [0, filter).
    lo = CeilDiv(lo + pad - (filter - 1), stride);
    hi = FloorDiv(hi + pad, stride);
    for (int d = 0; d < o.depth; ++d) {
      int exponent = config.dilation_cycle ? d % *config.dilation_cycle : d;
      int64_t dilation = 1;
      for (int e = 0; e < exponent; ++e) dilation *= config.dilation_growth_rate;
      conv(3, dilation, dilation);  // k1 convs add nothing
    }
  }
  conv(3, 1, 1);  // the level block's input conv, at the code rate
  return std::max(c - lo, hi - c);
}

}  // namespace bailando::model
