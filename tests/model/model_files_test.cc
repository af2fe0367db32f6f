// Model directories on disk: save/load round trips, and corrupt or mismatched files (truncated,
// wrong shape, missing / unexpected tensor, wrong dtype, NaN, random bytes, bad JSON), which must
// give errors naming the tensor or byte offset, never a crash.
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/generation/dance_model.h"
#include "core/model/gpt_step_engine.h"
#include "core/model/model_io.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/model/test_models.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando::model {
namespace {

namespace fs = std::filesystem;

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

struct EditableTensor {
  std::string name;
  TensorDtype dtype;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;
};

class ModelFilesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto config = ModelConfig::ReadFile(std::string(BAILANDO_SOURCE_DIR) +
                                        "/tests/model/data/tiny_config.json");
    ASSERT_TRUE(config.ok()) << config.status();
    auto model = InitModel(*config, 21);
    ASSERT_TRUE(model.ok()) << model.status();
    dir_ = new std::string(testing::ProcessTempDir("files-good"));
    ASSERT_TRUE(SaveModel(*model, *dir_).ok());
  }
  static void TearDownTestSuite() { delete dir_; }

  // The good directory's tensors, to edit and write back as a variant.
  static std::vector<EditableTensor> Tensors() {
    auto file = SafetensorsFile::Open(*dir_ + "/weights.safetensors");
    EXPECT_TRUE(file.ok()) << file.status();
    std::vector<EditableTensor> out;
    for (const auto& e : (*file)->entries()) {
      const uint8_t* p = (*file)->data(e);
      out.push_back({e.name, e.dtype, e.shape, std::vector<uint8_t>(p, p + e.byte_size)});
    }
    return out;
  }

  // A copy of the good directory whose weights are `tensors`.
  static std::string Variant(const std::string& name, const std::vector<EditableTensor>& tensors) {
    std::string dir = testing::ProcessTempDir(name);
    fs::copy_file(*dir_ + "/config.json", dir + "/config.json",
                  fs::copy_options::overwrite_existing);
    std::vector<SafetensorsTensor> out;
    for (const auto& t : tensors) out.push_back({t.name, t.dtype, t.shape, t.bytes});
    EXPECT_TRUE(WriteSafetensors(dir + "/weights.safetensors", out, {}).ok());
    return dir;
  }

  static void ExpectLoadError(const std::string& dir, const std::string& fragment) {
    auto model = LoadModel(dir);
    ASSERT_FALSE(model.ok()) << dir << " loaded, expected an error with: " << fragment;
    EXPECT_TRUE(absl::StrContains(model.status().message(), fragment)) << model.status();
    auto facade = DanceModel::Load(dir);  // the facade reports the same, never crashes
    EXPECT_FALSE(facade.ok());
  }

  static EditableTensor* Find(std::vector<EditableTensor>& tensors, const std::string& name) {
    for (auto& t : tensors) {
      if (t.name == name) return &t;
    }
    ADD_FAILURE() << "no tensor " << name;
    return &tensors[0];
  }

  static std::string* dir_;
};
std::string* ModelFilesTest::dir_ = nullptr;

TEST_F(ModelFilesTest, SavedDirectoryLoadsWithEqualTensors) {
  auto model = LoadModel(*dir_);
  ASSERT_TRUE(model.ok()) << model.status();
  auto file = SafetensorsFile::Open(*dir_ + "/weights.safetensors");
  ASSERT_TRUE(file.ok());
  for (const auto& [name, tensor] : StoredTensors(*model)) {
    const SafetensorsEntry* e = (*file)->Find(name);
    ASSERT_NE(e, nullptr) << name;
    EXPECT_EQ(std::memcmp(tensor.contiguous().data_ptr(), (*file)->data(*e), e->byte_size), 0)
        << name;
  }
  EXPECT_TRUE(DanceModel::Load(*dir_).ok());
}

TEST_F(ModelFilesTest, TruncatedWeightsAreErrors) {
  const std::vector<uint8_t> bytes = ReadBytes(*dir_ + "/weights.safetensors");
  uint64_t header = 0;
  for (int i = 7; i >= 0; --i) header = (header << 8) | bytes[i];
  for (size_t size : {size_t{0}, size_t{5}, size_t{8}, size_t{8 + header / 2}, size_t{8 + header},
                      bytes.size() / 2, bytes.size() - 1}) {
    std::string dir = testing::ProcessTempDir(absl::StrCat("truncated-", size));
    fs::copy_file(*dir_ + "/config.json", dir + "/config.json");
    WriteBytes(dir + "/weights.safetensors",
               std::vector<uint8_t>(bytes.begin(), bytes.begin() + size));
    auto model = LoadModel(dir);
    ASSERT_FALSE(model.ok()) << "size " << size;
    const std::string message(model.status().message());
    EXPECT_TRUE(absl::StrContains(message, "truncated") ||
                absl::StrContains(message, "runs past the end") ||
                absl::StrContains(message, "not valid JSON"))
        << "size " << size << ": " << message;
  }
}

TEST_F(ModelFilesTest, MissingTensorIsNamed) {
  auto tensors = Tensors();
  tensors.erase(
      std::remove_if(tensors.begin(), tensors.end(),
                     [](const EditableTensor& t) { return t.name == "gpt_head.ln_f.weight"; }),
      tensors.end());
  ExpectLoadError(Variant("missing", tensors), "missing tensor 'gpt_head.ln_f.weight'");
}

TEST_F(ModelFilesTest, UnexpectedTensorIsNamed) {
  auto tensors = Tensors();
  tensors.push_back({"gpt_head.extra.weight", TensorDtype::kF32, {2}, std::vector<uint8_t>(8, 0)});
  ExpectLoadError(Variant("unexpected", tensors), "unexpected tensor 'gpt_head.extra.weight'");
}

TEST_F(ModelFilesTest, WrongShapeIsNamed) {
  auto tensors = Tensors();
  Find(tensors, "vqvae_up.bottleneck.level_blocks.0.k")->shape = {
      32, 64};  // same bytes, transposed shape
  ExpectLoadError(Variant("shape", tensors),
                  "tensor 'vqvae_up.bottleneck.level_blocks.0.k' has shape [32, 64], the config "
                  "needs [64, 32]");
}

TEST_F(ModelFilesTest, WrongDtypeIsNamed) {
  auto tensors = Tensors();
  Find(tensors, "gpt_base.cond_emb.bias")->dtype = TensorDtype::kI32;  // same byte count
  ExpectLoadError(Variant("dtype-i32", tensors), "tensor 'gpt_base.cond_emb.bias' has dtype I32");
  tensors = Tensors();
  EditableTensor* t = Find(tensors, "gpt_base.cond_emb.bias");
  t->dtype = TensorDtype::kF64;
  t->bytes.resize(t->bytes.size() * 2);
  ExpectLoadError(Variant("dtype-f64", tensors), "has dtype F64");
}

TEST_F(ModelFilesTest, NonFiniteWeightsAreErrors) {
  auto tensors = Tensors();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(Find(tensors, "vqvae_down.decoders_root.0.out.bias")->bytes.data(), &nan, 4);
  ExpectLoadError(Variant("nan", tensors),
                  "tensor 'vqvae_down.decoders_root.0.out.bias' (file byte");
}

TEST_F(ModelFilesTest, RandomBytesAreErrors) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<uint8_t> bytes(rng() % 5000);
    for (auto& b : bytes) b = static_cast<uint8_t>(rng());
    std::string dir = testing::ProcessTempDir(absl::StrCat("random-", trial));
    fs::copy_file(*dir_ + "/config.json", dir + "/config.json");
    WriteBytes(dir + "/weights.safetensors", bytes);
    EXPECT_FALSE(LoadModel(dir).ok());
  }
}

TEST_F(ModelFilesTest, HeaderBitFlipsNeverCrash) {
  const std::vector<uint8_t> good = ReadBytes(*dir_ + "/weights.safetensors");
  uint64_t header = 0;
  for (int i = 7; i >= 0; --i) header = (header << 8) | good[i];
  std::mt19937 rng(6);
  std::string dir = testing::ProcessTempDir("flips");
  fs::copy_file(*dir_ + "/config.json", dir + "/config.json");
  int failed = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<uint8_t> bytes = good;
    bytes[rng() % (8 + header)] ^= static_cast<uint8_t>(1u << (rng() % 8));
    WriteBytes(dir + "/weights.safetensors", bytes);
    failed += !LoadModel(dir).ok();  // may load if the flip hit the metadata; must not crash
  }
  EXPECT_GT(failed, 30);
}

TEST_F(ModelFilesTest, BadOrMismatchedConfigIsAnError) {
  std::string dir = testing::ProcessTempDir("bad-json");
  fs::copy_file(*dir_ + "/weights.safetensors", dir + "/weights.safetensors");
  WriteBytes(dir + "/config.json", {'{', '"', 'a'});
  ExpectLoadError(dir, "config.json: not valid JSON");

  nlohmann::json config = nlohmann::json::parse(ReadBytes(*dir_ + "/config.json"));
  config["structure"]["up_half"]["width"] = 16;
  std::string text = config.dump();
  WriteBytes(dir + "/config.json", std::vector<uint8_t>(text.begin(), text.end()));
  ExpectLoadError(dir, "the config needs");

  fs::remove(dir + "/config.json");
  EXPECT_EQ(LoadModel(dir).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(LoadModel("/nonexistent/model").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(DanceModel::Load("/nonexistent/model").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ModelFilesTest, AttentionMasksAreOptionalButChecked) {
  auto tensors = Tensors();
  std::vector<float> tril(29 * 29, 0.0f);
  for (int i = 0; i < 29; ++i) {
    for (int j = 0; j <= i; ++j) tril[i * 29 + j] = 1.0f;
  }
  std::vector<uint8_t> bytes(tril.size() * 4);
  std::memcpy(bytes.data(), tril.data(), bytes.size());
  tensors.push_back({"gpt_base.blocks.0.attn.mask", TensorDtype::kF32, {1, 1, 29, 29}, bytes});
  EXPECT_TRUE(LoadModel(Variant("mask-ok", tensors)).ok());
  tensors.back().bytes[4] = 0x80;  // no longer tril
  tensors.back().bytes[5] = 0x3f;
  ExpectLoadError(Variant("mask-bad", tensors), "is not tril(ones(29, 29))");
}

TEST_F(ModelFilesTest, MisalignedFloat32DataIsCopied) {
  // Hand-made file whose data starts 2 bytes off a 4-byte boundary (the writer never does that).
  auto tensors = Tensors();
  nlohmann::json header = nlohmann::json::object();
  uint64_t offset = 0;
  std::vector<uint8_t> data;
  for (const auto& t : tensors) {
    header[t.name] = {{"dtype", TensorDtypeName(t.dtype)},
                      {"shape", t.shape},
                      {"data_offsets", {offset, offset + t.bytes.size()}}};
    offset += t.bytes.size();
    data.insert(data.end(), t.bytes.begin(), t.bytes.end());
  }
  std::string text = header.dump();
  while ((8 + text.size()) % 4 != 2) text.push_back(' ');
  std::vector<uint8_t> bytes(8);
  for (int i = 0; i < 8; ++i)
    bytes[i] = static_cast<uint8_t>(static_cast<uint64_t>(text.size()) >> (8 * i));
  bytes.insert(bytes.end(), text.begin(), text.end());
  bytes.insert(bytes.end(), data.begin(), data.end());
  std::string dir = testing::ProcessTempDir("misaligned");
  fs::copy_file(*dir_ + "/config.json", dir + "/config.json");
  WriteBytes(dir + "/weights.safetensors", bytes);
  auto a = LoadModel(dir);
  ASSERT_TRUE(a.ok()) << a.status();
  auto b = LoadModel(*dir_);
  ASSERT_TRUE(b.ok());
  auto ta = StoredTensors(*a), tb = StoredTensors(*b);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i)
    EXPECT_TRUE(torch::equal(ta[i].second, tb[i].second)) << ta[i].first;
}

TEST_F(ModelFilesTest, LoadLeavesTheGlobalGeneratorAlone) {
  // The modules are built without random initialisation (and the few draws of the stand-in
  // layers are undone), so loading does not move the generator InitModel and training seed.
  torch::manual_seed(7);
  const torch::Tensor expected = torch::rand({4});
  torch::manual_seed(7);
  ASSERT_TRUE(LoadModel(*dir_).ok());
  EXPECT_TRUE(torch::equal(torch::rand({4}), expected));
}

TEST_F(ModelFilesTest, LoadedKeyValueQueryAreStackedForTheEngine) {
  // LoadModel places each attention's key, value and query weights back to back, so that the
  // step engine uses them without a second copy.
  auto model = LoadModel(*dir_);
  ASSERT_TRUE(model.ok()) << model.status();
  auto& attn = *model->gpt->gpt_base->blocks[0]->as<Block>()->attn;
  const float* key = attn.key->weight.data_ptr<float>();
  EXPECT_EQ(attn.value->weight.data_ptr<float>(), key + attn.key->weight.numel());
  EXPECT_EQ(attn.query->weight.data_ptr<float>(), key + 2 * attn.key->weight.numel());
  auto engine = GptStepEngine::Create(model->gpt);
  ASSERT_TRUE(engine.ok()) << engine.status();
  EXPECT_EQ(attn.key->weight.data_ptr<float>(), key);  // rebound to the same memory, not a copy
}

TEST_F(ModelFilesTest, SavedStackGroupsLoadInPlaceFromTheMapping) {
  // SaveModel writes key, value, query (and head_up, head_down) back to back, so that they load
  // as views of the file mapping: no copy, no second buffer.
  auto model = LoadModel(*dir_);
  ASSERT_TRUE(model.ok()) << model.status();
  const SafetensorsFile& file = *model->weights_file;
  auto& attn = *model->gpt->gpt_head->blocks[1]->as<Block>()->attn;
  for (const auto& [name, tensor] :
       {std::pair{"gpt_head.blocks.1.attn.key.weight", attn.key->weight},
        std::pair{"gpt_head.blocks.1.attn.value.bias", attn.value->bias},
        std::pair{"gpt_head.head_down.weight", model->gpt->gpt_head->head_down->weight}}) {
    const SafetensorsEntry* entry = file.Find(name);
    ASSERT_NE(entry, nullptr) << name;
    EXPECT_EQ(tensor.data_ptr(), static_cast<const void*>(file.data(*entry))) << name;
  }
}

TEST_F(ModelFilesTest, InterleavedStackGroupsAreCopiedIntoStackedBuffers) {
  // Files from other writers (here: sorted by name, as this writer did before) interleave the
  // groups' members; they load as well, with each group copied once into one buffer.
  auto tensors = Tensors();
  std::sort(tensors.begin(), tensors.end(),
            [](const EditableTensor& a, const EditableTensor& b) { return a.name < b.name; });
  const std::string dir = Variant("interleaved", tensors);
  auto a = LoadModel(dir);
  auto b = LoadModel(*dir_);
  ASSERT_TRUE(a.ok() && b.ok()) << a.status();
  auto& attn = *a->gpt->gpt_base->blocks[0]->as<Block>()->attn;
  const float* key = attn.key->weight.data_ptr<float>();
  EXPECT_EQ(attn.value->weight.data_ptr<float>(), key + attn.key->weight.numel());
  EXPECT_EQ(attn.query->weight.data_ptr<float>(), key + 2 * attn.key->weight.numel());
  const SafetensorsEntry* entry = a->weights_file->Find("gpt_base.blocks.0.attn.key.weight");
  ASSERT_NE(entry, nullptr);
  EXPECT_NE(static_cast<const void*>(key), static_cast<const void*>(a->weights_file->data(*entry)));
  auto ta = StoredTensors(*a), tb = StoredTensors(*b);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    EXPECT_TRUE(torch::equal(ta[i].second, tb[i].second)) << ta[i].first;
  }
}

TEST_F(ModelFilesTest, InitModelIsDeterministicPerSeed) {
  auto config = ModelConfig::ReadFile(std::string(BAILANDO_SOURCE_DIR) +
                                      "/tests/model/data/tiny_config.json");
  auto a = InitModel(*config, 21), b = InitModel(*config, 21), c = InitModel(*config, 22);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  auto ta = StoredTensors(*a), tb = StoredTensors(*b), tc = StoredTensors(*c);
  bool all_equal_c = true;
  for (size_t i = 0; i < ta.size(); ++i) {
    EXPECT_TRUE(torch::equal(ta[i].second, tb[i].second)) << ta[i].first;
    all_equal_c = all_equal_c && torch::equal(ta[i].second, tc[i].second);
  }
  EXPECT_FALSE(all_equal_c);
  // The original's GPT initialisation: LayerNorm 1 / 0, Linear biases 0, pos_emb 0, std 0.02.
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(a->gpt->gpt_head->ln_f->weight, torch::ones({48})));
  EXPECT_TRUE(torch::equal(a->gpt->gpt_base->cond_emb->bias, torch::zeros({48})));
  EXPECT_TRUE(
      torch::equal(a->gpt->gpt_base->pos_emb, torch::zeros_like(a->gpt->gpt_base->pos_emb)));
  EXPECT_NEAR(a->gpt->gpt_base->tok_emb_up->weight.std().item<double>(), 0.02, 0.003);
}

}  // namespace
}  // namespace bailando::model
