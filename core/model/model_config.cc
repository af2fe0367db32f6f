// Parsing, validation and serialisation of the model config (config.json).
#include "core/model/model_config.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/common/file_io.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"

namespace bailando::model {
namespace {

using Json = nlohmann::json;

absl::Status KeyError(const std::string& path, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("config.json: '", path, "' ", what));
}

absl::Status ReadSmallInts(JsonObjectReader& r, const char* key, std::vector<int>* out) {
  RETURN_IF_ERROR(r.Read(key, out));
  for (size_t i = 0; i < out->size(); ++i) {
    if ((*out)[i] < 0 || (*out)[i] > (1 << 20)) {
      return r.Error(absl::StrCat(key, "[", i, "]"), "is out of range");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<VqvaeConfig> ParseVqvae(JsonObjectReader r) {
  VqvaeConfig c;
  RETURN_IF_ERROR(r.Read("levels", &c.levels));
  RETURN_IF_ERROR(ReadSmallInts(r, "downs_t", &c.downs_t));
  RETURN_IF_ERROR(ReadSmallInts(r, "strides_t", &c.strides_t));
  RETURN_IF_ERROR(r.Read("emb_width", &c.emb_width));
  RETURN_IF_ERROR(r.Read("l_bins", &c.l_bins));
  RETURN_IF_ERROR(r.ReadOptional("l_mu", &c.l_mu));
  RETURN_IF_ERROR(r.ReadOptional("commit", &c.commit));
  RETURN_IF_ERROR(ReadSmallInts(r, "hvqvae_multipliers", &c.hvqvae_multipliers));
  RETURN_IF_ERROR(r.Read("width", &c.width));
  RETURN_IF_ERROR(r.Read("depth", &c.depth));
  RETURN_IF_ERROR(r.Read("m_conv", &c.m_conv));
  RETURN_IF_ERROR(r.Read("dilation_growth_rate", &c.dilation_growth_rate));
  // The YAML writes `None` for "no cycle"; converted configs may carry it as the string.
  if (const Json* cycle = r.Find("dilation_cycle");
      cycle != nullptr && !(cycle->is_string() && cycle->get<std::string>() == "None")) {
    int value = 0;
    RETURN_IF_ERROR(r.Read("dilation_cycle", &value));
    c.dilation_cycle = value;
  }
  RETURN_IF_ERROR(r.ReadOptional("sample_length", &c.sample_length));
  RETURN_IF_ERROR(r.Read("use_bottleneck", &c.use_bottleneck));
  RETURN_IF_ERROR(r.Read("joint_channel", &c.joint_channel));
  RETURN_IF_ERROR(r.Read("vqvae_reverse_decoder_dilation", &c.vqvae_reverse_decoder_dilation));
  RETURN_IF_ERROR(r.Finish());
  return c;
}

absl::StatusOr<GptPartConfig> ParseGptPart(JsonObjectReader r, bool needs_music,
                                           double default_pdrop) {
  GptPartConfig c;
  c.embd_pdrop = c.resid_pdrop = c.attn_pdrop = default_pdrop;
  RETURN_IF_ERROR(r.Read("vocab_size_up", &c.vocab_size_up));
  RETURN_IF_ERROR(r.Read("vocab_size_down", &c.vocab_size_down));
  RETURN_IF_ERROR(r.Read("block_size", &c.block_size));
  RETURN_IF_ERROR(r.Read("n_layer", &c.n_layer));
  RETURN_IF_ERROR(r.Read("n_head", &c.n_head));
  RETURN_IF_ERROR(r.Read("n_embd", &c.n_embd));
  if (needs_music) {
    RETURN_IF_ERROR(r.Read("n_music", &c.n_music));
  } else {
    RETURN_IF_ERROR(r.ReadOptional("n_music", &c.n_music));
  }
  RETURN_IF_ERROR(r.ReadOptional("embd_pdrop", &c.embd_pdrop));
  RETURN_IF_ERROR(r.ReadOptional("resid_pdrop", &c.resid_pdrop));
  RETURN_IF_ERROR(r.ReadOptional("attn_pdrop", &c.attn_pdrop));
  // The original YAML carries these; its modules never read them.
  r.Ignore("vocab_size");
  r.Ignore("n_music_emb");
  RETURN_IF_ERROR(r.Finish());
  return c;
}

Json VqvaeToJson(const VqvaeConfig& c) {
  Json j;
  j["levels"] = c.levels;
  j["downs_t"] = c.downs_t;
  j["strides_t"] = c.strides_t;
  j["emb_width"] = c.emb_width;
  j["l_bins"] = c.l_bins;
  j["l_mu"] = c.l_mu;
  j["commit"] = c.commit;
  j["hvqvae_multipliers"] = c.hvqvae_multipliers;
  j["width"] = c.width;
  j["depth"] = c.depth;
  j["m_conv"] = c.m_conv;
  j["dilation_growth_rate"] = c.dilation_growth_rate;
  j["dilation_cycle"] = c.dilation_cycle ? Json(*c.dilation_cycle) : Json(nullptr);
  j["sample_length"] = c.sample_length;
  j["use_bottleneck"] = c.use_bottleneck;
  j["joint_channel"] = c.joint_channel;
  j["vqvae_reverse_decoder_dilation"] = c.vqvae_reverse_decoder_dilation;
  return j;
}

Json GptPartToJson(const GptPartConfig& c, bool with_music) {
  Json j;
  j["embd_pdrop"] = c.embd_pdrop;
  j["resid_pdrop"] = c.resid_pdrop;
  j["attn_pdrop"] = c.attn_pdrop;
  j["vocab_size_up"] = c.vocab_size_up;
  j["vocab_size_down"] = c.vocab_size_down;
  j["block_size"] = c.block_size;
  j["n_layer"] = c.n_layer;
  j["n_head"] = c.n_head;
  j["n_embd"] = c.n_embd;
  if (with_music) j["n_music"] = c.n_music;
  return j;
}

absl::Status ValidateVqvae(const VqvaeConfig& c, const std::string& path) {
  auto bad = [&](const std::string& key, const std::string& what) {
    return KeyError(path + key, what);
  };
  if (c.levels < 1 || c.levels > 8) return bad("levels", "must be in [1, 8]");
  if (static_cast<int>(c.downs_t.size()) != c.levels)
    return bad("downs_t", "must have `levels` entries");
  if (static_cast<int>(c.strides_t.size()) != c.levels)
    return bad("strides_t", "must have `levels` entries");
  if (static_cast<int>(c.hvqvae_multipliers.size()) != c.levels) {
    return bad("hvqvae_multipliers", "must have `levels` entries");
  }
  for (int level = 0; level < c.levels; ++level) {
    if (c.downs_t[level] < 1 || c.downs_t[level] > 8)
      return bad("downs_t", "entries must be in [1, 8]");
    // Conv1d(k = 2s, stride s, pad s/2) halves exactly only for even strides, which the
    // original's shape assertions require as well.
    if (c.strides_t[level] < 2 || c.strides_t[level] % 2 != 0)
      return bad("strides_t", "entries must be even and >= 2");
    if (c.hvqvae_multipliers[level] < 1) return bad("hvqvae_multipliers", "entries must be >= 1");
  }
  if (c.emb_width < 1) return bad("emb_width", "must be >= 1");
  if (c.l_bins < 1) return bad("l_bins", "must be >= 1");
  if (c.width < 1) return bad("width", "must be >= 1");
  if (c.depth < 1) return bad("depth", "must be >= 1");
  if (!(c.m_conv > 0) || static_cast<int>(c.m_conv * c.width) < 1)
    return bad("m_conv", "must give an inner width >= 1");
  if (c.dilation_growth_rate < 1) return bad("dilation_growth_rate", "must be >= 1");
  if (c.dilation_cycle && *c.dilation_cycle < 1)
    return bad("dilation_cycle", "must be >= 1 or None");
  if (!c.use_bottleneck)
    return bad("use_bottleneck", "must be true (generation needs the codebook)");
  if (c.joint_channel != 3)
    return bad("joint_channel", "must be 3 (xyz positions; rotmat is not supported)");
  int64_t frames = c.frames_per_code();
  if (frames > 4096) return bad("downs_t", "gives more than 4096 frames per code");
  return absl::OkStatus();
}

absl::Status ValidateGptPart(const GptPartConfig& c, const GptConfig& gpt,
                             const std::string& path) {
  auto bad = [&](const std::string& key, const std::string& what) {
    return KeyError(path + key, what);
  };
  if (c.n_layer < 1 || c.n_layer > 256) return bad("n_layer", "must be in [1, 256]");
  if (c.n_head < 1) return bad("n_head", "must be >= 1");
  if (c.n_embd < 1 || c.n_embd % c.n_head != 0)
    return bad("n_embd", "must be a positive multiple of n_head");
  if (c.block_size != gpt.block_size)
    return bad("block_size", "must equal structure_generate.block_size");
  if (c.vocab_size_up < 1) return bad("vocab_size_up", "must be >= 1");
  if (c.vocab_size_down < 1) return bad("vocab_size_down", "must be >= 1");
  for (double p : {c.embd_pdrop, c.resid_pdrop, c.attn_pdrop}) {
    if (p < 0 || p >= 1) return bad("*_pdrop", "must be in [0, 1)");
  }
  return absl::OkStatus();
}

}  // namespace

int64_t VqvaeConfig::frames_per_code() const {
  if (downs_t.empty() || strides_t.empty()) return 0;
  int64_t frames = 1;
  for (int i = 0; i < downs_t[0] && frames <= (1 << 20); ++i) frames *= strides_t[0];
  return frames;
}

absl::Status ModelConfig::Validate() const {
  if (format_version != kModelFormatVersion) {
    return KeyError(
        "format_version",
        absl::StrCat("is ", format_version, "; this build reads version ", kModelFormatVersion));
  }
  if (name.empty()) return KeyError("name", "must not be empty");
  RETURN_IF_ERROR(ValidateVqvae(up_half, "structure.up_half."));
  RETURN_IF_ERROR(ValidateVqvae(down_half, "structure.down_half."));
  if (joint_channel != 3) return KeyError("structure.joint_channel", "must be 3");
  if (up_half.frames_per_code() != down_half.frames_per_code()) {
    return KeyError("structure.down_half.downs_t", "must give the same frames per code as up_half");
  }
  const std::string g = "structure_generate.";
  if (gpt.name != "CrossCondGPT2" && gpt.name != "CrossCondGPT2AC") {
    return KeyError(g + "name", "must be CrossCondGPT2 or CrossCondGPT2AC");
  }
  if (gpt.block_size < 2 || gpt.block_size > 4096)
    return KeyError(g + "block_size", "must be in [2, 4096]");
  RETURN_IF_ERROR(ValidateGptPart(gpt.base, gpt, g + "base."));
  RETURN_IF_ERROR(ValidateGptPart(gpt.head, gpt, g + "head."));
  if (gpt.head.n_embd != gpt.base.n_embd)
    return KeyError(g + "head.n_embd", "must equal base.n_embd");
  if (gpt.base.n_music < 1) return KeyError(g + "base.n_music", "must be >= 1");
  if (gpt.base.n_music != gpt.n_music) return KeyError(g + "n_music", "must equal base.n_music");
  if (gpt.base.vocab_size_up != up_half.l_bins || gpt.head.vocab_size_up != up_half.l_bins) {
    return KeyError(g + "base.vocab_size_up",
                    "and head.vocab_size_up must equal structure.up_half.l_bins");
  }
  if (gpt.base.vocab_size_down != down_half.l_bins ||
      gpt.head.vocab_size_down != down_half.l_bins) {
    return KeyError(g + "base.vocab_size_down",
                    "and head.vocab_size_down must equal structure.down_half.l_bins");
  }
  bool actor_critic = gpt.name == "CrossCondGPT2AC";
  if (actor_critic != gpt.critic_net.has_value()) {
    return KeyError(g + "critic_net", actor_critic ? "is required by CrossCondGPT2AC"
                                                   : "is only allowed with name CrossCondGPT2AC");
  }
  if (gpt.critic_net) {
    RETURN_IF_ERROR(ValidateGptPart(*gpt.critic_net, gpt, g + "critic_net."));
    if (gpt.critic_net->n_embd != gpt.base.n_embd)
      return KeyError(g + "critic_net.n_embd", "must equal base.n_embd");
  }
  if (default_start_up < 0 || default_start_up >= up_half.l_bins) {
    return KeyError("default_start_codes.up", absl::StrCat("must be in [0, ", up_half.l_bins, ")"));
  }
  if (default_start_down < 0 || default_start_down >= down_half.l_bins) {
    return KeyError("default_start_codes.down",
                    absl::StrCat("must be in [0, ", down_half.l_bins, ")"));
  }
  return absl::OkStatus();
}

std::string ModelConfig::ToJson() const {
  Json j;
  j["format"] = kModelFormatName;
  j["format_version"] = format_version;
  j["name"] = name;
  j["default_start_codes"] = {{"up", default_start_up}, {"down", default_start_down}};
  Json structure;
  structure["name"] = "SepVQVAER";
  structure["up_half"] = VqvaeToJson(up_half);
  structure["down_half"] = VqvaeToJson(down_half);
  structure["use_bottleneck"] = true;
  structure["joint_channel"] = joint_channel;
  j["structure"] = structure;
  Json generate;
  generate["name"] = gpt.name;
  generate["block_size"] = gpt.block_size;
  generate["base"] = GptPartToJson(gpt.base, /*with_music=*/true);
  generate["head"] = GptPartToJson(gpt.head, /*with_music=*/false);
  if (gpt.critic_net) generate["critic_net"] = GptPartToJson(*gpt.critic_net, /*with_music=*/false);
  generate["n_music"] = gpt.n_music;
  generate["n_music_emb"] = gpt.n_music_emb;
  j["structure_generate"] = generate;
  if (precision) j["precision"] = PrecisionName(*precision);
  return j.dump(2) + "\n";
}

std::string ModelConfig::ToString() const {
  std::string critic =
      gpt.critic_net ? absl::StrCat(", critic ", gpt.critic_net->n_layer, " layers") : "";
  return absl::StrCat(name, ": vqvae up ", up_half.l_bins, "x", up_half.emb_width, " (W ",
                      up_half.width, "), down ", down_half.l_bins, "x", down_half.emb_width, " (W ",
                      down_half.width, "), ", up_half.frames_per_code(), " frames/code; ", gpt.name,
                      " ", gpt.base.n_layer, "+", gpt.head.n_layer, " layers x ", gpt.base.n_embd,
                      "/", gpt.base.n_head, " heads, block ", gpt.block_size, critic,
                      "; start codes ", default_start_up, ",", default_start_down,
                      precision ? absl::StrCat("; precision ", PrecisionName(*precision)) : "");
}

absl::StatusOr<ModelConfig> ModelConfig::Parse(const std::string& json_text) {
  ASSIGN_OR_RETURN(const Json root, ParseJson(json_text, "config.json"));
  ASSIGN_OR_RETURN(JsonObjectReader top, JsonObjectReader::Of(root, "config.json"));
  ModelConfig c;
  std::string format;
  RETURN_IF_ERROR(top.Read("format", &format));
  if (format != kModelFormatName) {
    return KeyError("format", absl::StrCat("is '", format, "', expected '", kModelFormatName, "'"));
  }
  RETURN_IF_ERROR(top.Read("format_version", &c.format_version));
  RETURN_IF_ERROR(top.Read("name", &c.name));
  ASSIGN_OR_RETURN(JsonObjectReader starts, top.Object("default_start_codes"));
  RETURN_IF_ERROR(starts.Read("up", &c.default_start_up));
  RETURN_IF_ERROR(starts.Read("down", &c.default_start_down));
  RETURN_IF_ERROR(starts.Finish());

  ASSIGN_OR_RETURN(JsonObjectReader structure, top.Object("structure"));
  ASSIGN_OR_RETURN(JsonObjectReader up, structure.Object("up_half"));
  ASSIGN_OR_RETURN(c.up_half, ParseVqvae(std::move(up)));
  ASSIGN_OR_RETURN(JsonObjectReader down, structure.Object("down_half"));
  ASSIGN_OR_RETURN(c.down_half, ParseVqvae(std::move(down)));
  RETURN_IF_ERROR(structure.Read("joint_channel", &c.joint_channel));
  structure.Ignore("name");            // always SepVQVAER
  structure.Ignore("use_bottleneck");  // per half, above
  RETURN_IF_ERROR(structure.Finish());

  ASSIGN_OR_RETURN(JsonObjectReader generate, top.Object("structure_generate"));
  RETURN_IF_ERROR(generate.Read("name", &c.gpt.name));
  RETURN_IF_ERROR(generate.Read("block_size", &c.gpt.block_size));
  ASSIGN_OR_RETURN(JsonObjectReader base, generate.Object("base"));
  ASSIGN_OR_RETURN(c.gpt.base, ParseGptPart(std::move(base), /*needs_music=*/true, 0.1));
  ASSIGN_OR_RETURN(JsonObjectReader head, generate.Object("head"));
  ASSIGN_OR_RETURN(c.gpt.head, ParseGptPart(std::move(head), /*needs_music=*/false, 0.1));
  c.gpt.head.n_music = c.gpt.base.n_music;
  ASSIGN_OR_RETURN(std::optional<JsonObjectReader> critic, generate.OptionalObject("critic_net"));
  if (critic) {
    ASSIGN_OR_RETURN(GptPartConfig critic_config,
                     ParseGptPart(std::move(*critic), /*needs_music=*/false, 0.0));
    critic_config.n_music = c.gpt.base.n_music;
    c.gpt.critic_net = critic_config;
  }
  c.gpt.n_music = c.gpt.base.n_music;
  RETURN_IF_ERROR(generate.ReadOptional("n_music", &c.gpt.n_music));
  c.gpt.n_music_emb = c.gpt.base.n_embd;
  RETURN_IF_ERROR(generate.ReadOptional("n_music_emb", &c.gpt.n_music_emb));
  RETURN_IF_ERROR(generate.Finish());
  std::optional<std::string> precision;
  RETURN_IF_ERROR(top.ReadOptional("precision", &precision));
  if (precision) {
    absl::StatusOr<Precision> parsed = ParsePrecision(*precision);
    if (!parsed.ok()) {
      return KeyError("precision", absl::StrCat("is invalid (", parsed.status().message(), ")"));
    }
    c.precision = *parsed;
  }
  top.Ignore("training");  // the training stages' options (core/train/train_config.h)
  RETURN_IF_ERROR(top.Finish());
  RETURN_IF_ERROR(c.Validate());
  return c;
}

absl::StatusOr<ModelConfig> ModelConfig::ReadFile(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string text, bailando::ReadFile(path));
  auto config = Parse(text);
  if (!config.ok()) {
    return absl::Status(config.status().code(),
                        absl::StrCat(path, ": ", config.status().message()));
  }
  return config;
}

}  // namespace bailando::model
