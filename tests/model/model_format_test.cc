// The model config (config.json) and the safetensors container, without LibTorch: parsing,
// validation messages, round trips, and malformed containers.
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/model/model_config.h"
#include "core/model/safetensors.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"

namespace bailando::model {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Source(const std::string& relative) {
  return std::string(BAILANDO_SOURCE_DIR) + "/" + relative;
}

TEST(ModelConfigTest, ShippedConfigsAreTheOriginalAistppOnes) {
  auto gpt = ModelConfig::ReadFile(Source("configs/cc_motion_gpt.json"));
  ASSERT_TRUE(gpt.ok()) << gpt.status();
  EXPECT_EQ(gpt->up_half.width, 512);
  EXPECT_EQ(gpt->up_half.l_bins, 512);
  EXPECT_EQ(gpt->down_half.emb_width, 512);
  EXPECT_EQ(gpt->up_half.frames_per_code(), 8);
  EXPECT_EQ(gpt->gpt.name, "CrossCondGPT2");
  EXPECT_EQ(gpt->gpt.base.n_layer, 6);
  EXPECT_EQ(gpt->gpt.head.n_layer, 6);
  EXPECT_EQ(gpt->gpt.base.n_head, 12);
  EXPECT_EQ(gpt->gpt.base.n_embd, 768);
  EXPECT_EQ(gpt->gpt.block_size, 29);
  EXPECT_EQ(gpt->default_start_up, 423);
  EXPECT_EQ(gpt->default_start_down, 12);
  EXPECT_FALSE(gpt->gpt.critic_net.has_value());

  auto ac = ModelConfig::ReadFile(Source("configs/actor_critic.json"));
  ASSERT_TRUE(ac.ok()) << ac.status();
  EXPECT_EQ(ac->gpt.name, "CrossCondGPT2AC");
  ASSERT_TRUE(ac->gpt.critic_net.has_value());
  EXPECT_EQ(ac->gpt.critic_net->n_layer, 3);
  EXPECT_EQ(ac->gpt.critic_net->vocab_size_up, 1);
  EXPECT_EQ(ac->gpt.critic_net->attn_pdrop, 0.0);
}

TEST(ModelConfigTest, ToJsonRoundTrips) {
  auto config = ModelConfig::ReadFile(Source("configs/actor_critic.json"));
  ASSERT_TRUE(config.ok());
  auto again = ModelConfig::Parse(config->ToJson());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->ToJson(), config->ToJson());
  EXPECT_NE(config->ToString().find("CrossCondGPT2AC"), std::string::npos);
}

// "precision": optional; written back only when set; a name that is no precision is an error
// naming the key and the value.
TEST(ModelConfigTest, PrecisionIsAnOptionalDefault) {
  const std::string tiny = ReadFile(Source("tests/model/data/tiny_config.json"));
  auto plain = ModelConfig::Parse(tiny);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_FALSE(plain->precision.has_value());
  EXPECT_FALSE(absl::StrContains(plain->ToJson(), "precision"));
  EXPECT_FALSE(absl::StrContains(plain->ToString(), "precision"));

  nlohmann::json j = nlohmann::json::parse(tiny);
  j["precision"] = "int8";
  auto int8 = ModelConfig::Parse(j.dump());
  ASSERT_TRUE(int8.ok()) << int8.status();
  ASSERT_TRUE(int8->precision.has_value());
  EXPECT_EQ(*int8->precision, Precision::kInt8);
  EXPECT_TRUE(absl::StrContains(int8->ToJson(), "\"precision\": \"int8\"")) << int8->ToJson();
  EXPECT_TRUE(absl::StrContains(int8->ToString(), "precision int8")) << int8->ToString();
  auto again = ModelConfig::Parse(int8->ToJson());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->precision, std::optional<Precision>(Precision::kInt8));

  for (const char* name : {"fp32", "bf16"}) {
    j["precision"] = name;
    auto parsed = ModelConfig::Parse(j.dump());
    ASSERT_TRUE(parsed.ok()) << parsed.status();
    EXPECT_STREQ(PrecisionName(*parsed->precision), name);
  }
  j["precision"] = "fp16";
  auto bad = ModelConfig::Parse(j.dump());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(bad.status().message(), "'precision'")) << bad.status();
  EXPECT_TRUE(absl::StrContains(bad.status().message(), "fp16")) << bad.status();
  j["precision"] = 8;
  bad = ModelConfig::Parse(j.dump());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(bad.status().message(), "'precision'")) << bad.status();
}

// Applies `edit` to the tiny config's JSON and expects a parse error mentioning `fragment`.
void ExpectError(const std::function<void(nlohmann::json&)>& edit, const std::string& fragment) {
  nlohmann::json j = nlohmann::json::parse(ReadFile(Source("tests/model/data/tiny_config.json")));
  edit(j);
  auto config = ModelConfig::Parse(j.dump());
  ASSERT_FALSE(config.ok()) << "accepted an edit that should fail with: " << fragment;
  EXPECT_TRUE(absl::StrContains(config.status().message(), fragment)) << config.status();
}

TEST(ModelConfigTest, ErrorsNameTheKey) {
  ExpectError([](auto& j) { j.erase("format"); }, "'format' is missing");
  ExpectError([](auto& j) { j["format_version"] = 2; }, "format_version");
  ExpectError([](auto& j) { j["structure"]["up_half"].erase("width"); }, "structure.up_half.width");
  ExpectError([](auto& j) { j["structure"]["down_half"]["l_bins"] = "many"; },
              "structure.down_half.l_bins");
  ExpectError([](auto& j) { j["structure"]["up_half"]["strides_t"] = {3}; }, "strides_t");
  ExpectError([](auto& j) { j["structure"]["up_half"]["use_bottleneck"] = false; },
              "use_bottleneck");
  ExpectError([](auto& j) { j["structure_generate"]["base"]["n_head"] = 5; }, "base.n_embd");
  ExpectError([](auto& j) { j["structure_generate"]["head"]["vocab_size_up"] = 63; },
              "vocab_size_up");
  ExpectError([](auto& j) { j["structure_generate"]["head"]["block_size"] = 30; },
              "head.block_size");
  ExpectError([](auto& j) { j["structure_generate"]["name"] = "CrossCondGPT2AC"; }, "critic_net");
  ExpectError([](auto& j) { j["default_start_codes"]["up"] = 64; }, "default_start_codes.up");
  ExpectError([](auto& j) { j["structure_generate"]["base"]["n_layer"] = 1.5; },
              "must be an integer");
  auto bad = ModelConfig::Parse("{not json");
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(absl::StrContains(bad.status().message(), "not valid JSON"));
  EXPECT_FALSE(ModelConfig::Parse("[1, 2]").ok());
  EXPECT_EQ(ModelConfig::ReadFile("/nonexistent/config.json").status().code(),
            absl::StatusCode::kNotFound);
}

std::vector<uint8_t> Bytes(const std::vector<float>& v) {
  std::vector<uint8_t> b(v.size() * 4);
  std::memcpy(b.data(), v.data(), b.size());
  return b;
}

// A safetensors file from a header object and data bytes, as an attacker would write one.
std::vector<uint8_t> RawFile(const nlohmann::json& header, size_t data_bytes) {
  std::string text = header.dump();
  std::vector<uint8_t> out(8);
  uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(n >> (8 * i));
  out.insert(out.end(), text.begin(), text.end());
  out.resize(out.size() + data_bytes, 0);
  return out;
}

void ExpectCorrupt(std::vector<uint8_t> bytes, const std::string& fragment) {
  auto file = SafetensorsFile::FromBytes(std::move(bytes), "test.safetensors");
  ASSERT_FALSE(file.ok()) << "accepted a file that should fail with: " << fragment;
  EXPECT_TRUE(absl::StrContains(file.status().message(), fragment)) << file.status();
}

TEST(SafetensorsTest, WritesAndReadsBackAlignedTensors) {
  const std::string path =
      std::string(BAILANDO_BINARY_DIR) + "/test-tmp-safetensors-roundtrip.safetensors";
  std::vector<uint8_t> a = Bytes({1, 2, 3, 4, 5, 6});
  std::vector<uint8_t> half = {0x00, 0x3c, 0x00, 0x40, 0x00, 0x42};  // F16 1, 2, 3
  std::vector<SafetensorsTensor> tensors = {{"half", TensorDtype::kF16, {3}, half},
                                            {"a.weight", TensorDtype::kF32, {2, 3}, a},
                                            {"empty", TensorDtype::kF32, {0, 5}, {}}};
  ASSERT_TRUE(WriteSafetensors(path, tensors, {{"k", "v"}}).ok());
  auto file = SafetensorsFile::Open(path);
  ASSERT_TRUE(file.ok()) << file.status();
  EXPECT_EQ((*file)->metadata().at("k"), "v");
  const SafetensorsEntry* e = (*file)->Find("a.weight");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(e->offset % 8, 0u) << "F32 data should start 8-byte aligned";
  EXPECT_EQ(std::memcmp((*file)->data(*e), a.data(), a.size()), 0);
  const SafetensorsEntry* h = (*file)->Find("half");
  ASSERT_NE(h, nullptr);
  EXPECT_EQ(h->dtype, TensorDtype::kF16);
  EXPECT_EQ(std::memcmp((*file)->data(*h), half.data(), half.size()), 0);
  EXPECT_EQ((*file)->Find("empty")->byte_size, 0u);
  // Larger elements first; within a size, the caller's order (a.weight before empty).
  EXPECT_LT(e->offset, h->offset);
  EXPECT_EQ((*file)->Find("empty")->offset, e->offset + e->byte_size);
  EXPECT_EQ((*file)->Find("missing"), nullptr);
  std::remove(path.c_str());

  EXPECT_FALSE(WriteSafetensors(path, {{"x", TensorDtype::kF32, {4}, a}}, {}).ok())
      << "byte count mismatch";
  EXPECT_FALSE(WriteSafetensors(
                   path, {{"x", TensorDtype::kF32, {6}, a}, {"x", TensorDtype::kF32, {6}, a}}, {})
                   .ok());
}

TEST(SafetensorsTest, ReleasedPagesReadBackFromTheFile) {
  // Release drops resident pages of a range; reading it again re-reads the file, so the bytes
  // are unchanged. A range outside the mapping is ignored.
  const std::string path =
      std::string(BAILANDO_BINARY_DIR) + "/test-tmp-safetensors-release.safetensors";
  std::vector<float> values(3 * 4096);
  for (size_t i = 0; i < values.size(); ++i) values[i] = static_cast<float>(i) * 0.5f;
  const std::vector<uint8_t> bytes = Bytes(values);
  ASSERT_TRUE(WriteSafetensors(path, {{"w", TensorDtype::kF32, {3, 4096}, bytes}}, {}).ok());
  auto file = SafetensorsFile::Open(path);
  ASSERT_TRUE(file.ok()) << file.status();
  const SafetensorsEntry& entry = *(*file)->Find("w");
  const uint8_t* data = (*file)->data(entry);
  ASSERT_EQ(std::memcmp(data, bytes.data(), bytes.size()), 0);
  (*file)->Release(data + 1000, entry.byte_size - 1000);
  (*file)->Release(entry);
  EXPECT_EQ(std::memcmp(data, bytes.data(), bytes.size()), 0);
  (*file)->Release(bytes.data(), bytes.size());  // not in the mapping: no effect, no crash
  EXPECT_EQ(std::memcmp(data, bytes.data(), bytes.size()), 0);
  std::remove(path.c_str());
}

TEST(SafetensorsTest, RejectsMalformedContainers) {
  using Json = nlohmann::json;
  ExpectCorrupt({1, 2, 3}, "truncated");
  ExpectCorrupt({0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0, '{', '}'}, "runs past the end");
  std::vector<uint8_t> not_json = {5, 0, 0, 0, 0, 0, 0, 0, '{', 'a', ':', '1', '}'};
  ExpectCorrupt(not_json, "not valid JSON");
  ExpectCorrupt(RawFile(Json::array(), 0), "not a JSON object");
  Json good = {{"t", {{"dtype", "F32"}, {"shape", {2}}, {"data_offsets", {0, 8}}}}};
  EXPECT_TRUE(SafetensorsFile::FromBytes(RawFile(good, 8), "ok").ok());
  ExpectCorrupt(RawFile(good, 4), "truncated");
  ExpectCorrupt(RawFile(good, 12), "belong to no tensor");
  Json bad = good;
  bad["t"]["dtype"] = "F33";
  ExpectCorrupt(RawFile(bad, 8), "unknown dtype 'F33'");
  bad = good;
  bad["t"]["shape"] = {3};
  ExpectCorrupt(RawFile(bad, 8), "needs 12 bytes");
  bad = good;
  bad["t"]["shape"] = {-1};
  ExpectCorrupt(RawFile(bad, 8), "non-negative");
  bad = good;
  bad["t"]["data_offsets"] = {8, 0};
  ExpectCorrupt(RawFile(bad, 8), "reversed");
  bad = good;
  bad["u"] = {{"dtype", "F32"}, {"shape", {2}}, {"data_offsets", {4, 12}}};
  ExpectCorrupt(RawFile(bad, 12), "overlaps");
  bad = good;
  bad["u"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {12, 16}}};
  ExpectCorrupt(RawFile(bad, 16), "belong to no tensor");
  bad = good;
  bad["__metadata__"] = {{"k", 1}};
  ExpectCorrupt(RawFile(bad, 8), "__metadata__");
  bad = good;
  bad["t"].erase("data_offsets");
  ExpectCorrupt(RawFile(bad, 8), "data_offsets");
  // Duplicate keys, which a lenient JSON reader would silently merge.
  std::string dup =
      R"({"t":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"t":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})";
  std::vector<uint8_t> dup_bytes(8);
  dup_bytes[0] = static_cast<uint8_t>(dup.size());
  dup_bytes.insert(dup_bytes.end(), dup.begin(), dup.end());
  dup_bytes.resize(dup_bytes.size() + 8);
  ExpectCorrupt(dup_bytes, "twice");
}

TEST(SafetensorsTest, RandomBytesAndBitFlipsNeverCrash) {
  std::mt19937 rng(11);
  nlohmann::json header = {{"a", {{"dtype", "F32"}, {"shape", {4, 4}}, {"data_offsets", {0, 64}}}},
                           {"b", {{"dtype", "BF16"}, {"shape", {3}}, {"data_offsets", {64, 70}}}}};
  const std::vector<uint8_t> valid = RawFile(header, 70);
  ASSERT_TRUE(SafetensorsFile::FromBytes(valid, "valid").ok());
  int rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<uint8_t> bytes;
    if (trial % 3 == 0) {
      bytes.resize(rng() % 200);
      for (auto& b : bytes) b = static_cast<uint8_t>(rng());
      if (bytes.size() >= 8 && trial % 2) {  // plausible header length
        bytes[0] = static_cast<uint8_t>(rng() % (bytes.size() - 7));
        std::memset(bytes.data() + 1, 0, 7);
      }
    } else {
      bytes = valid;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f)
        bytes[rng() % (bytes.size() - 70)] ^= static_cast<uint8_t>(1u << (rng() % 8));
      if (trial % 5 == 0) bytes.resize(rng() % bytes.size());
    }
    auto file = SafetensorsFile::FromBytes(bytes, "fuzz");
    if (!file.ok()) {
      ++rejected;
      continue;
    }
    // Whatever parsed must be self-consistent: every entry inside the file.
    for (const auto& e : (*file)->entries()) ASSERT_LE(e.offset + e.byte_size, bytes.size());
  }
  EXPECT_GT(rejected, 1000);
}

}  // namespace
}  // namespace bailando::model
