// Bailando model configuration: the fields of the original YAML `structure` (SepVQVAER) and
// `structure_generate` (CrossCondGPT2 / CrossCondGPT2AC) plus the project's own fields, parsed
// from a model directory's config.json and validated. No LibTorch here.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/precision.h"

namespace bailando::model {

inline constexpr const char* kModelFormatName = "bailando-model";
inline constexpr int kModelFormatVersion = 1;

// One VQ-VAE of the choreographic memory (`structure.up_half` / `structure.down_half`).
struct VqvaeConfig {
  int levels = 1;
  std::vector<int> downs_t = {3};    // downsampling steps per level
  std::vector<int> strides_t = {2};  // stride of each downsampling step
  int emb_width = 512;               // code vector width E
  int l_bins = 512;                  // codebook size K
  double l_mu = 0.99;                // codebook EMA rate (training)
  double commit = 0.02;              // commitment loss weight (training)
  std::vector<int> hvqvae_multipliers = {1};
  int width = 512;      // conv channels W
  int depth = 3;        // residual blocks per Resnet1D
  double m_conv = 1.0;  // inner width of a residual block = int(m_conv * W)
  int dilation_growth_rate = 3;
  std::optional<int> dilation_cycle;  // None in Bailando
  int sample_length = 240;            // training window in frames
  bool use_bottleneck = true;
  int joint_channel = 3;
  bool vqvae_reverse_decoder_dilation = true;

  // Frames per code at level 0: strides_t[0] ^ downs_t[0] (8 in Bailando).
  int64_t frames_per_code() const;
};

// One transformer stack of the GPT (`structure_generate.base` / `.head` / `.critic_net`).
struct GptPartConfig {
  int vocab_size_up = 512;
  int vocab_size_down = 512;
  int block_size = 29;
  int n_layer = 6;
  int n_head = 12;
  int n_embd = 768;
  int n_music = 438;  // base only: width of a music feature frame
  double embd_pdrop = 0.1;
  double resid_pdrop = 0.1;
  double attn_pdrop = 0.1;
};

struct GptConfig {
  std::string name = "CrossCondGPT2";  // or "CrossCondGPT2AC" (adds critic_net)
  int block_size = 29;
  GptPartConfig base;
  GptPartConfig head;
  std::optional<GptPartConfig> critic_net;  // present for the actor-critic variant
  int n_music = 438;
  int n_music_emb = 768;
};

struct ModelConfig {
  int format_version = kModelFormatVersion;
  std::string name;
  int64_t default_start_up = 423;  // the original AIST++ demo's start codes
  int64_t default_start_down = 12;
  VqvaeConfig up_half;
  VqvaeConfig down_half;
  int joint_channel = 3;
  GptConfig gpt;
  // "precision": the GPT's linear-layer arithmetic this model runs by default (precision.h);
  // unset = fp32. LoadOptions.precision (--precision) overrides it.
  std::optional<Precision> precision;

  // Checks every cross-field constraint (widths divisible by heads, vocabularies equal to the
  // codebooks, start codes inside them, ...). Parse() calls it.
  absl::Status Validate() const;
  // config.json text (stable key order, 2-space indent).
  std::string ToJson() const;
  // One line for logs: "name: vqvae 512x512 (W 512), gpt 6+6 x 768/12 block 29, critic 3".
  std::string ToString() const;

  // Parses config.json text. Missing required keys, unknown keys and bad values are errors naming
  // the key path; "training" (core/train/train_config.h) and the original YAML's unused keys
  // (vocab_size, n_music_emb in a GPT part) are accepted.
  static absl::StatusOr<ModelConfig> Parse(const std::string& json_text);
  static absl::StatusOr<ModelConfig> ReadFile(const std::string& path);
};

}  // namespace bailando::model
