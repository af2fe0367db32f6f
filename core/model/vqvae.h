// The choreographic memory: SepVQVAER (two VQ-VAEs, `vqvae_up` and `vqvae_down` with a root
// velocity decoder) as LibTorch modules whose parameter names equal the original state_dict keys
// (lisiyao21/Bailando models/sep_vqvae_root.py, vqvae.py, vqvae_root.py, encdec.py, resnet.py,
// bottleneck.py). Tensor layout follows the original: poses (B, T, C), conv activations (B, C, T).
#pragma once

#include <torch/torch.h>

#include <optional>
#include <utility>
#include <vector>

#include "core/common/smpl_skeleton.h"
#include "core/model/model_config.h"

namespace bailando::model {

// A Sequential that can itself be stored in a Sequential (LibTorch's own cannot: its forward is
// templated). The original nests nn.Sequential inside nn.Sequential; child names stay 0, 1, ...
class TensorSequentialImpl : public torch::nn::SequentialImpl {
 public:
  using torch::nn::SequentialImpl::SequentialImpl;
  torch::Tensor forward(torch::Tensor x) {
    return torch::nn::SequentialImpl::forward(std::move(x));
  }
};
TORCH_MODULE(TensorSequential);

// x + Conv1d(n_state -> n_in, k1)(ReLU(Conv1d(n_in -> n_state, k3, dilation d, pad d)(ReLU(x)))).
class ResConv1DBlockImpl : public torch::nn::Module {
 public:
  ResConv1DBlockImpl(int64_t n_in, int64_t n_state, int64_t dilation);
  torch::Tensor forward(const torch::Tensor& x);  // (B, W, T) -> (B, W, T)
  int64_t dilation() const { return dilation_; }

  torch::nn::Sequential model;  // 0 ReLU, 1 Conv1d(k3), 2 ReLU, 3 Conv1d(k1)

 private:
  int64_t dilation_;
};
TORCH_MODULE(ResConv1DBlock);

// `depth` residual blocks with dilations growth^0, growth^1, ... (reversed in the decoder).
class Resnet1DImpl : public torch::nn::Module {
 public:
  Resnet1DImpl(int64_t n_in, int depth, double m_conv, int dilation_growth_rate,
               std::optional<int> dilation_cycle, bool reverse_dilation);
  torch::Tensor forward(const torch::Tensor& x);  // (B, W, T) -> (B, W, T)
  std::vector<int64_t> dilations() const;         // in execution order

  torch::nn::Sequential model;
};
TORCH_MODULE(Resnet1D);

// Hyper-parameters shared by the conv blocks of one VQ-VAE level (the original's block_kwargs).
struct ConvBlockOptions {
  int64_t width = 512;
  int depth = 3;
  double m_conv = 1.0;
  int dilation_growth_rate = 3;
  std::optional<int> dilation_cycle;
  bool reverse_decoder_dilation = true;
};

// down_t x [Conv1d(in, W, 2s, s, s/2) -> Resnet1D], then Conv1d(W, out, 3, 1, 1).
class EncoderConvBlockImpl : public torch::nn::Module {
 public:
  EncoderConvBlockImpl(int64_t input_emb_width, int64_t output_emb_width, int down_t, int stride_t,
                       const ConvBlockOptions& options);
  torch::Tensor forward(const torch::Tensor& x);  // (B, in, T) -> (B, out, T / s^down_t)

  torch::nn::Sequential model;
};
TORCH_MODULE(EncoderConvBlock);

// Conv1d(out, W, 3, 1, 1), then down_t x [Resnet1D (reversed dilations) -> ConvTranspose1d(W, W or
// in for the last, 2s, s, s/2)].
class DecoderConvBlockImpl : public torch::nn::Module {
 public:
  DecoderConvBlockImpl(int64_t input_emb_width, int64_t output_emb_width, int down_t, int stride_t,
                       const ConvBlockOptions& options);
  torch::Tensor forward(const torch::Tensor& x);  // (B, out, t) -> (B, in, t * s^down_t)

  torch::nn::Sequential model;
};
TORCH_MODULE(DecoderConvBlock);

class EncoderImpl : public torch::nn::Module {
 public:
  EncoderImpl(int64_t input_emb_width, int64_t output_emb_width, int levels,
              const std::vector<int>& downs_t, const std::vector<int>& strides_t,
              const ConvBlockOptions& options);
  // (B, C_in, T) -> one (B, E, T_level) tensor per level (the original returns all of them).
  std::vector<torch::Tensor> forward(const torch::Tensor& x);

  torch::nn::ModuleList level_blocks;
};
TORCH_MODULE(Encoder);

class DecoderImpl : public torch::nn::Module {
 public:
  DecoderImpl(int64_t input_emb_width, int64_t output_emb_width, int levels,
              const std::vector<int>& downs_t, const std::vector<int>& strides_t,
              const ConvBlockOptions& options);
  // The original's forward(xs, all_levels=False): the coarsest given latent only.
  torch::Tensor forward(const torch::Tensor& x);  // (B, E, t) -> (B, C_in, t * frames_per_code)

  torch::nn::ModuleList level_blocks;
  torch::nn::Conv1d out{nullptr};
};
TORCH_MODULE(Decoder);

// One codebook: buffer `k` (K, E). Nearest-code search by squared L2, as the original computes it.
class BottleneckBlockImpl : public torch::nn::Module {
 public:
  BottleneckBlockImpl(int64_t k_bins, int64_t emb_width);
  torch::Tensor Encode(const torch::Tensor& x);      // (B, E, T) float -> (B, T) int64
  torch::Tensor Decode(const torch::Tensor& codes);  // (B, T) int64 -> (B, E, T) float

  torch::Tensor k;
  int64_t k_bins, emb_width;
};
TORCH_MODULE(BottleneckBlock);

class BottleneckImpl : public torch::nn::Module {
 public:
  BottleneckImpl(int64_t l_bins, int64_t emb_width, int levels);
  BottleneckBlockImpl* level(int i) { return level_blocks[i]->as<BottleneckBlock>(); }

  torch::nn::ModuleList level_blocks;
};
TORCH_MODULE(Bottleneck);

// One VQ-VAE (the original VQVAE, or VQVAER when `with_root_decoder`: a second decoder
// `decoders_root` whose 3 output channels replace the first 3 of the main decoder's output).
// Only level 0 is used for generation (as in the original's decode/encode paths), but every
// level's modules exist so that multi-level checkpoints load.
class VQVAEImpl : public torch::nn::Module {
 public:
  VQVAEImpl(const VqvaeConfig& config, int64_t input_dim, bool with_root_decoder);

  torch::Tensor EncodeLatent(const torch::Tensor& x);  // (B, T, C_in) -> (B, E, T / fpc), level 0
  torch::Tensor Encode(const torch::Tensor& x);        // (B, T, C_in) -> (B, T / fpc) int64
  torch::Tensor DecodeLatent(const torch::Tensor& latent);  // (B, E, t) -> (B, t * fpc, C_in)
  torch::Tensor Decode(const torch::Tensor& codes);         // (B, t) int64 -> (B, t * fpc, C_in)

  bool has_root_decoder() const { return decoders_root->size() > 0; }
  const VqvaeConfig& config() const { return config_; }

  torch::nn::ModuleList encoders, decoders, decoders_root;
  Bottleneck bottleneck{nullptr};

 private:
  VqvaeConfig config_;
};
TORCH_MODULE(VQVAE);

class SepVQVAERImpl : public torch::nn::Module {
 public:
  SepVQVAERImpl(const VqvaeConfig& up_half, const VqvaeConfig& down_half);

  // pose (B, T, 72) model space -> codes (B, T / 8) int64 per half. The lower half's root
  // channels are zeroed before encoding, as in the original (on a copy: `pose` is not modified).
  std::pair<torch::Tensor, torch::Tensor> Encode(const torch::Tensor& pose);
  // codes (B, t) per half -> pose (B, 8t, 72) in model space (channels 0..2 = root velocity).
  torch::Tensor Decode(const torch::Tensor& codes_up, const torch::Tensor& codes_down);

  VQVAE vqvae_up{nullptr}, vqvae_down{nullptr};
};
TORCH_MODULE(SepVQVAER);

// Codes of context a decoder output frame depends on, on either side of its own code (the
// receptive field of Conv1d(k3) -> [Resnet1D -> ConvTranspose1d] x down_t -> Conv1d(k3), in codes).
int64_t DecoderContextCodes(const VqvaeConfig& config);

}  // namespace bailando::model
