// Parity with the original Bailando code on the reference model (tests/data/bailando-tiny): its
// checkpoints are converted by tools/convert_bailando_checkpoint.py inside the test run, then keys,
// logits, greedy codes, poses, joints and encode codes are compared with what the original
// produced.
#include <torch/torch.h>

#include <cstdio>
#include <map>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/common/npy.h"
#include "core/generation/dance_model.h"
#include "core/model/gpt_step_engine.h"
#include "core/model/model_io.h"
#include "core/model/pose.h"
#include "gtest/gtest.h"
#include "tests/model/test_models.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

using testing::ConvertedReferenceModel;
using testing::ReferenceModelPath;

NpyArray Fixture(const std::string& name) {
  auto array = ReadNpy(ReferenceModelPath(name + ".npy"));
  EXPECT_TRUE(array.ok()) << array.status();
  return array.ok() ? *array : NpyArray{};
}

torch::Tensor FloatTensor(const NpyArray& a) {
  std::vector<float> v = a.ToFloat();
  return torch::from_blob(v.data(), a.shape, torch::kFloat).clone();
}

torch::Tensor LongTensor(const NpyArray& a) {
  std::vector<int64_t> v = *a.ToInt64();
  return torch::from_blob(v.data(), a.shape, torch::kLong).clone();
}

std::vector<int64_t> Longs(const NpyArray& a) { return *a.ToInt64(); }

// max |a - b| / max |b|: the pose tolerance measure of tests/data/README.md.
double RelativeError(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>() / b.abs().max().item<double>();
}

class ModelParityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::string dir = ConvertedReferenceModel();
    ASSERT_FALSE(dir.empty());
    auto model = model::LoadModel(dir);
    ASSERT_TRUE(model.ok()) << model.status();
    model_ = new model::BailandoModel(std::move(*model));
    auto facade = DanceModel::Load(dir);
    ASSERT_TRUE(facade.ok()) << facade.status();
    facade_ = new std::shared_ptr<DanceModel>(*facade);
  }
  static void TearDownTestSuite() {
    delete facade_;
    delete model_;
    facade_ = nullptr;
    model_ = nullptr;
  }
  // The sampler's conditioning (fixture music.npy, first frame already dropped) with a leading
  // frame put back: the facade drops m[0] itself.
  static std::vector<float> FacadeMusic() {
    std::vector<float> music(kMusicFeatureDim, 0.0f);
    std::vector<float> cond = Fixture("music").ToFloat();
    music.insert(music.end(), cond.begin(), cond.end());
    return music;
  }

  static model::BailandoModel* model_;
  static std::shared_ptr<DanceModel>* facade_;
};
model::BailandoModel* ModelParityTest::model_ = nullptr;
std::shared_ptr<DanceModel>* ModelParityTest::facade_ = nullptr;

TEST_F(ModelParityTest, StateDictKeysAndShapesEqualTheCheckpoints) {
  const std::string listing = testing::ProcessTempDir("keys") + "/keys.txt";
  const std::string command = absl::StrCat(
      BAILANDO_PYTHON, " ", BAILANDO_SOURCE_DIR, "/tests/model/list_checkpoint_keys.py ",
      ReferenceModelPath("vqvae.pt"), " ", ReferenceModelPath("gpt.pt"), " > ", listing);
  ASSERT_EQ(testing::RunCommand(command), 0) << command;
  std::FILE* f = std::fopen(listing.c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::map<std::string, std::string> expected;
  char line[4096];
  while (std::fgets(line, sizeof(line), f)) {
    std::vector<std::string> parts = absl::StrSplit(absl::StripSuffix(line, "\n"), '\t');
    ASSERT_EQ(parts.size(), 2u) << line;
    expected[parts[0]] = parts[1];
  }
  std::fclose(f);
  ASSERT_GT(expected.size(), 100u);

  auto config = model::ModelConfig::ReadFile(ConvertedReferenceModel() + "/config.json");
  ASSERT_TRUE(config.ok()) << config.status();
  auto built = model::BuildModel(*config);
  ASSERT_TRUE(built.ok()) << built.status();
  std::map<std::string, std::string> ours;
  for (const auto& [name, tensor] : model::StateDict(*built)) {
    std::string shape;
    for (int64_t d : tensor.sizes()) absl::StrAppend(&shape, shape.empty() ? "" : ",", d);
    ours[name] = shape;
  }
  for (const auto& [name, shape] : expected) {
    auto it = ours.find(name);
    ASSERT_NE(it, ours.end()) << "the model has no " << name;
    EXPECT_EQ(it->second, shape) << name;
  }
  for (const auto& [name, shape] : ours) EXPECT_TRUE(expected.count(name)) << "extra key " << name;
}

TEST_F(ModelParityTest, WindowLogitsMatchTheOriginal) {
  c10::InferenceMode guard;
  torch::Tensor up = LongTensor(Fixture("window_up")).view({1, -1});
  torch::Tensor down = LongTensor(Fixture("window_down")).view({1, -1});
  torch::Tensor music = FloatTensor(Fixture("music")).narrow(0, 0, up.size(1)).unsqueeze(0);
  model::HeadOutput logits = model_->gpt->forward(up, down, music);
  torch::Tensor expected_up = FloatTensor(Fixture("window_logits_up"));
  torch::Tensor expected_down = FloatTensor(Fixture("window_logits_down"));
  EXPECT_LT((logits.up[0] - expected_up).abs().max().item<double>(), 1e-4);
  EXPECT_LT((logits.down[0] - expected_down).abs().max().item<double>(), 1e-4);
}

TEST_F(ModelParityTest, StepEngineLogitsMatchTheOriginalWithAndWithoutCache) {
  // With the window starting at code 0, the causal mask makes step t's last-position logits the
  // full window's row t - 1: so the cached path (one new time step per call) is checked row by row.
  auto engine = model::GptStepEngine::Create(model_->gpt);
  ASSERT_TRUE(engine.ok()) << engine.status();
  std::vector<int64_t> up = Longs(Fixture("window_up")), down = Longs(Fixture("window_down"));
  std::vector<float> music = Fixture("music").ToFloat();
  torch::Tensor expected_up = FloatTensor(Fixture("window_logits_up"));
  torch::Tensor expected_down = FloatTensor(Fixture("window_logits_down"));
  model::GptStreamCache cached, uncached;
  for (int64_t t = 1; t <= static_cast<int64_t>(up.size()); ++t) {
    model::GptStepInput in{&cached, 0, t, music.data(), up.data(), down.data(), true};
    EXPECT_EQ((*engine)->NewTokens(in),
              3);  // t = 1: the whole (one-step) window; later: one new time step
    model::GptStepInput recompute{&uncached, 0, t, music.data(), up.data(), down.data(), false};
    EXPECT_EQ((*engine)->NewTokens(recompute), 3 * t);
    auto a = (*engine)->Step({in});
    auto b = (*engine)->Step({recompute});
    ASSERT_TRUE(a.ok() && b.ok());
    for (const auto* out : {&*a, &*b}) {
      EXPECT_LT((out->logits_up[0] - expected_up[t - 1]).abs().max().item<double>(), 1e-4)
          << "t " << t;
      EXPECT_LT((out->logits_down[0] - expected_down[t - 1]).abs().max().item<double>(), 1e-4)
          << "t " << t;
    }
  }
}

TEST_F(ModelParityTest, GreedyCodesEqualTheOriginalDefaultWindow) {
  SessionOptions options;  // the start codes come from the converted config (first_codes.npy)
  std::vector<float> music = FacadeMusic();
  auto codes =
      (*facade_)->Generate(music, static_cast<int64_t>(music.size()) / kMusicFeatureDim, options);
  ASSERT_TRUE(codes.ok()) << codes.status();
  EXPECT_EQ(codes->up, Longs(Fixture("greedy_codes_up")));
  EXPECT_EQ(codes->down, Longs(Fixture("greedy_codes_down")));
}

TEST_F(ModelParityTest, GreedyCodesEqualTheOriginalShift15) {
  SessionOptions options;
  options.shift = 15;
  std::vector<int64_t> first = Longs(Fixture("first_codes"));
  options.start_up = first[0];
  options.start_down = first[1];
  std::vector<float> music = FacadeMusic();
  auto codes =
      (*facade_)->Generate(music, static_cast<int64_t>(music.size()) / kMusicFeatureDim, options);
  ASSERT_TRUE(codes.ok()) << codes.status();
  EXPECT_EQ(codes->up, Longs(Fixture("greedy_shift15_codes_up")));
  EXPECT_EQ(codes->down, Longs(Fixture("greedy_shift15_codes_down")));
}

TEST_F(ModelParityTest, ShiftModeWithAndWithoutCacheReuseGivesIdenticalCodes) {
  auto engine = model::GptStepEngine::Create(model_->gpt);
  ASSERT_TRUE(engine.ok());
  std::vector<float> cond = Fixture("music").ToFloat();
  const int64_t steps = static_cast<int64_t>(cond.size()) / kMusicFeatureDim;
  for (int shift : {1, 5, 15, 27}) {
    std::vector<int64_t> codes_up[2], codes_down[2];
    int64_t reused_steps = 0;
    for (int reuse = 0; reuse < 2; ++reuse) {
      model::GptStreamCache cache;
      codes_up[reuse] = {19};
      codes_down[reuse] = {25};
      for (int64_t k = 0; k < steps; ++k) {
        // The reference's window (docs/bailando-model.md).
        const int64_t span = 28;
        int64_t context = k + 1, start = 0;
        if (k >= span) {
          const int64_t period = span - shift + 1;
          context = shift + ((k - span - 1) % period + period) % period;
          start = k + 1 - context;
        }
        model::GptStepInput in{&cache,
                               start,
                               context,
                               cond.data() + start * kMusicFeatureDim,
                               codes_up[reuse].data() + start,
                               codes_down[reuse].data() + start,
                               reuse == 1};
        if (reuse && (*engine)->NewTokens(in) == 3) ++reused_steps;
        auto out = (*engine)->Step({in});
        ASSERT_TRUE(out.ok()) << out.status();
        codes_up[reuse].push_back(out->logits_up.argmax(-1).item<int64_t>());
        codes_down[reuse].push_back(out->logits_down.argmax(-1).item<int64_t>());
      }
    }
    EXPECT_EQ(codes_up[0], codes_up[1]) << "shift " << shift;
    EXPECT_EQ(codes_down[0], codes_down[1]) << "shift " << shift;
    EXPECT_GT(reused_steps, steps / 2) << "shift " << shift << ": the cache was hardly used";
  }
}

TEST_F(ModelParityTest, DecodedPosesAndJointsMatchTheOriginal) {
  for (const std::string prefix : {"greedy", "greedy_shift15"}) {
    c10::InferenceMode guard;
    torch::Tensor up = LongTensor(Fixture(prefix + "_codes_up")).view({1, -1});
    torch::Tensor down = LongTensor(Fixture(prefix + "_codes_down")).view({1, -1});
    torch::Tensor raw = model_->vqvae->Decode(up, down)[0].contiguous();  // (8N, 72)
    EXPECT_LT(RelativeError(raw, FloatTensor(Fixture(prefix + "_pose_raw"))), 1e-4) << prefix;

    torch::Tensor integrated = raw.clone();
    float root[3] = {0, 0, 0};
    model::IntegrateRoot(integrated.data_ptr<float>(), integrated.size(0), root);
    EXPECT_LT(RelativeError(integrated, FloatTensor(Fixture(prefix + "_pose"))), 1e-4) << prefix;

    DanceCodes codes{Longs(Fixture(prefix + "_codes_up")), Longs(Fixture(prefix + "_codes_down"))};
    auto joints = (*facade_)->DecodeJoints(codes);
    ASSERT_TRUE(joints.ok()) << joints.status();
    torch::Tensor world = torch::from_blob(joints->data(), {raw.size(0), 72}, torch::kFloat);
    EXPECT_LT(RelativeError(world, FloatTensor(Fixture(prefix + "_joints"))), 1e-4) << prefix;
  }
}

TEST_F(ModelParityTest, EncodeCodesEqualTheOriginal) {
  c10::InferenceMode guard;
  torch::Tensor pose = FloatTensor(Fixture("encode_input")).unsqueeze(0);  // (1, 512, 72)
  torch::Tensor before = pose.clone();
  auto [up, down] = model_->vqvae->Encode(pose);
  EXPECT_TRUE(torch::equal(pose, before)) << "Encode must not modify its input";
  std::vector<int64_t> got_up(up.data_ptr<int64_t>(), up.data_ptr<int64_t>() + up.numel());
  std::vector<int64_t> got_down(down.data_ptr<int64_t>(), down.data_ptr<int64_t>() + down.numel());
  EXPECT_EQ(got_up, Longs(Fixture("encode_codes_up")));
  EXPECT_EQ(got_down, Longs(Fixture("encode_codes_down")));
}

TEST_F(ModelParityTest, ConverterRejectsBadInputWithExitCode2) {
  const std::string out = testing::ProcessTempDir("bad-convert");
  const std::string converter = absl::StrCat(BAILANDO_PYTHON, " ", BAILANDO_SOURCE_DIR,
                                             "/tools/convert_bailando_checkpoint.py");
  const std::string ok_args =
      absl::StrCat(" --vqvae ", ReferenceModelPath("vqvae.pt"), " --gpt ",
                   ReferenceModelPath("gpt.pt"), " --config ", ReferenceModelPath("config.yaml"));
  // Default start codes 423,12 do not fit the fixture's 64-entry codebooks.
  EXPECT_EQ(testing::RunCommand(converter + ok_args + " --out " + out + " 2>/dev/null"), 2);
  // Swapped checkpoints, a missing file, a config that is not YAML.
  EXPECT_EQ(testing::RunCommand(absl::StrCat(converter, " --vqvae ", ReferenceModelPath("gpt.pt"),
                                             " --gpt ", ReferenceModelPath("vqvae.pt"),
                                             " --config ", ReferenceModelPath("config.yaml"),
                                             " --start-codes 1,2 --out ", out, " 2>/dev/null")),
            2);
  EXPECT_EQ(testing::RunCommand(converter + ok_args + " --start-codes 1,2 --out " + out +
                                " --vqvae /nonexistent.pt 2>/dev/null"),
            2);
  EXPECT_EQ(testing::RunCommand(absl::StrCat(converter, " --vqvae ", ReferenceModelPath("vqvae.pt"),
                                             " --gpt ", ReferenceModelPath("gpt.pt"), " --config ",
                                             ReferenceModelPath("music.npy"),
                                             " --start-codes 1,2 --out ", out, " 2>/dev/null")),
            2);
}

TEST_F(ModelParityTest, SixteenBitStorageStaysCloseToFloat32) {
  // The demo model ships in 16 bits; widening at load must give logits close to the F32 model.
  for (auto dtype : {model::TensorDtype::kF16, model::TensorDtype::kBF16}) {
    const std::string dir =
        testing::ProcessTempDir(absl::StrCat("sixteen-", model::TensorDtypeName(dtype)));
    ASSERT_TRUE(model::SaveModel(*model_, dir, dtype).ok());
    auto loaded = model::LoadModel(dir);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    c10::InferenceMode guard;
    torch::Tensor up = LongTensor(Fixture("window_up")).view({1, -1});
    torch::Tensor down = LongTensor(Fixture("window_down")).view({1, -1});
    torch::Tensor music = FloatTensor(Fixture("music")).narrow(0, 0, up.size(1)).unsqueeze(0);
    torch::Tensor a = model_->gpt->forward(up, down, music).up;
    torch::Tensor b = loaded->gpt->forward(up, down, music).up;
    const double tolerance = dtype == model::TensorDtype::kF16 ? 1e-2 : 1e-1;
    EXPECT_LT((a - b).abs().max().item<double>(), tolerance) << model::TensorDtypeName(dtype);
    EXPECT_GT((a - b).abs().max().item<double>(), 0.0) << "16-bit storage should round something";
  }
}

}  // namespace
}  // namespace bailando
