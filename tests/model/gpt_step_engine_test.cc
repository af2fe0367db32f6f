// The ragged batched step engine: a stream's logits do not depend on its batch companions or on
// the thread count (bit for bit), cached and recomputed windows agree, and the row-stable GEMM
// holds at the full model's matrix sizes. Uses seeded random models (no fixture needed).
#include "core/model/gpt_step_engine.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <filesystem>
#include <mutex>
#include <random>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/model/model_io.h"
#include "gtest/gtest.h"

namespace bailando::model {
namespace {

absl::StatusOr<ModelConfig> TinyConfig() {
  return ModelConfig::ReadFile(std::string(BAILANDO_SOURCE_DIR) +
                               "/tests/model/data/tiny_config.json");
}

// Restores the process's intra-op thread count after a test changes it.
class ThreadCount {
 public:
  explicit ThreadCount(int n) : previous_(at::get_num_threads()) { at::set_num_threads(n); }
  ~ThreadCount() { at::set_num_threads(previous_); }

 private:
  int previous_;
};

// One generation stream driven directly against the engine, greedy on the logits.
struct Stream {
  int shift = 0;             // 0 = default window
  std::vector<float> music;  // conditioning rows (cond[j] for code j)
  std::vector<int64_t> up, down;
  GptStreamCache cache;
  std::vector<torch::Tensor> logits;  // per step: cat(up, down) logits

  GptStepInput Next(bool reuse) {
    const int64_t k = static_cast<int64_t>(up.size()) - 1, span = 28;
    int64_t context = k + 1, start = 0;
    if (k >= span) {
      const int64_t s = shift == 0 ? span : shift, period = span - s + 1;
      context = s + ((k - span - 1) % period + period) % period;
      start = k + 1 - context;
    }
    return GptStepInput{
        &cache, start, context, music.data() + start * 438, up.data() + start, down.data() + start,
        reuse};
  }
  void Take(const GptStepOutput& out, int64_t row) {
    logits.push_back(torch::cat({out.logits_up[row], out.logits_down[row]}).clone());
    up.push_back(out.logits_up[row].argmax().item<int64_t>());
    down.push_back(out.logits_down[row].argmax().item<int64_t>());
  }
};

Stream MakeStream(int seed, int shift, int64_t steps, int64_t vocab) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Stream s;
  s.shift = shift;
  s.music.resize(static_cast<size_t>(steps * 438));
  for (float& v : s.music) v = normal(rng);
  s.up = {static_cast<int64_t>(rng() % vocab)};
  s.down = {static_cast<int64_t>(rng() % vocab)};
  return s;
}

class GptStepEngineTest : public ::testing::Test {
 protected:
  virtual Precision precision() const { return Precision::kFp32; }

  void SetUp() override {
    if (precision() == Precision::kBf16 && !CpuHasBf16()) {
      GTEST_SKIP() << "this CPU has no AVX512-BF16; bf16 falls back to fp32 (precision_test)";
    }
    auto config = TinyConfig();
    ASSERT_TRUE(config.ok()) << config.status();
    auto model = InitModel(*config, 7);
    ASSERT_TRUE(model.ok()) << model.status();
    model_ = std::move(*model);
    // Random pos_emb (init leaves it zero) so that a wrong position anywhere shows up.
    torch::NoGradGuard no_grad;
    model_.gpt->gpt_base->pos_emb.normal_(0.0, 0.5);
    auto engine = GptStepEngine::Create(model_.gpt, precision());
    ASSERT_TRUE(engine.ok()) << engine.status();
    engine_ = std::move(*engine);
    ASSERT_EQ(engine_->precision(), precision());
  }

  // Runs each stream alone for `steps` steps.
  void RunAlone(std::vector<Stream>* streams, int64_t steps, bool reuse) {
    for (Stream& s : *streams) {
      for (int64_t k = 0; k < steps; ++k) {
        auto out = engine_->Step({s.Next(reuse)});
        ASSERT_TRUE(out.ok()) << out.status();
        s.Take(*out, 0);
      }
    }
  }

  BailandoModel model_;
  std::unique_ptr<GptStepEngine> engine_;
};

// The batch and thread guarantees, for every precision.
class EnginePrecisionTest : public GptStepEngineTest,
                            public ::testing::WithParamInterface<Precision> {
 protected:
  Precision precision() const override { return GetParam(); }
};

TEST_P(EnginePrecisionTest, StreamResultsDoNotDependOnBatchCompanions) {
  for (int threads : {1, 2}) {
    ThreadCount thread_count(threads);
    // 46 steps: past the first 28 (window start 0) and through a whole shift-15 cycle.
    const int64_t steps = 46;
    // Default window, cyclic windows, and streams that join the batch late, so that a batch mixes
    // KV-cached steps, recomputed windows and different window lengths.
    const std::vector<int> shifts = {0, 15, 5, 0, 27};
    const std::vector<int64_t> joins = {0, 0, 3, 17, 29};
    std::vector<Stream> alone, batched;
    for (size_t i = 0; i < shifts.size(); ++i) {
      alone.push_back(MakeStream(100 + static_cast<int>(i), shifts[i], steps, 64));
      batched.push_back(MakeStream(100 + static_cast<int>(i), shifts[i], steps, 64));
    }
    RunAlone(&alone, steps, /*reuse=*/true);
    int64_t mixed_batches = 0;
    for (int64_t tick = 0; tick < steps + 30; ++tick) {
      std::vector<GptStepInput> inputs;
      std::vector<Stream*> members;
      std::set<int64_t> tokens;
      for (size_t i = 0; i < batched.size(); ++i) {
        Stream& s = batched[i];
        const int64_t done = static_cast<int64_t>(s.up.size()) - 1;
        if (tick >= joins[i] && done < steps) {
          inputs.push_back(s.Next(true));
          tokens.insert(engine_->NewTokens(inputs.back()));
          members.push_back(&s);
        }
      }
      if (inputs.empty()) continue;
      if (tokens.size() > 1) ++mixed_batches;
      auto out = engine_->Step(inputs);
      ASSERT_TRUE(out.ok()) << out.status();
      for (size_t m = 0; m < members.size(); ++m) members[m]->Take(*out, static_cast<int64_t>(m));
    }
    EXPECT_GT(mixed_batches, 10);
    for (size_t i = 0; i < alone.size(); ++i) {
      EXPECT_EQ(alone[i].up, batched[i].up) << "stream " << i << ", " << threads << " threads";
      EXPECT_EQ(alone[i].down, batched[i].down) << "stream " << i << ", " << threads << " threads";
      for (int64_t k = 0; k < steps; ++k) {
        ASSERT_TRUE(torch::equal(alone[i].logits[k], batched[i].logits[k]))
            << "stream " << i << " step " << k << ", " << threads << " threads: logits differ by "
            << (alone[i].logits[k] - batched[i].logits[k]).abs().max().item<double>();
      }
    }
  }
}

TEST_P(EnginePrecisionTest, ResultsDoNotDependOnTheThreadCount) {
  std::vector<Stream> runs[2];
  for (int t = 0; t < 2; ++t) {
    ThreadCount thread_count(t + 1);
    for (int shift : {0, 15}) runs[t].push_back(MakeStream(5, shift, 40, 64));
    RunAlone(&runs[t], 40, /*reuse=*/true);
  }
  for (size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].up, runs[1][i].up);
    for (size_t k = 0; k < runs[0][i].logits.size(); ++k) {
      ASSERT_TRUE(torch::equal(runs[0][i].logits[k], runs[1][i].logits[k]))
          << "stream " << i << " step " << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Precisions, EnginePrecisionTest,
                         ::testing::Values(Precision::kFp32, Precision::kBf16, Precision::kInt8),
                         [](const ::testing::TestParamInfo<Precision>& info) {
                           return std::string(PrecisionName(info.param));
                         });

// bf16 and int8 logits against fp32's on the same (teacher-forced) windows: the codes fp32
// chose, so that one different argmax does not send the sequences apart.
class LowPrecisionEngineTest : public EnginePrecisionTest {};

TEST_P(LowPrecisionEngineTest, LogitsStayCloseToFp32OnTheSameContexts) {
  auto fp32_engine = GptStepEngine::Create(model_.gpt, Precision::kFp32);
  ASSERT_TRUE(fp32_engine.ok());
  int64_t steps = 0, agreements = 0;
  double max_error = 0, max_logit = 0;
  for (int shift : {0, 15}) {
    Stream reference = MakeStream(21 + shift, shift, 50, 64);
    for (int64_t k = 0; k < 50; ++k) {
      GptStepInput in = reference.Next(true);
      GptStreamCache cache;
      GptStepInput low = in;
      low.cache = &cache;  // a fresh cache: the window is recomputed from fp32's codes
      low.reuse_cache = false;
      auto out = engine_->Step({low});
      auto expected = (*fp32_engine)->Step({in});
      ASSERT_TRUE(out.ok() && expected.ok());
      for (const auto& [a, b] : {std::pair{out->logits_up, expected->logits_up},
                                 std::pair{out->logits_down, expected->logits_down}}) {
        max_error = std::max(max_error, (a - b).abs().max().item<double>());
        max_logit = std::max(max_logit, b.abs().max().item<double>());
        agreements += a.argmax().item<int64_t>() == b.argmax().item<int64_t>();
        ++steps;
      }
      reference.Take(*expected, 0);
    }
  }
  RecordProperty("max_logit_error", std::to_string(max_error));
  RecordProperty("top1_agreement", std::to_string(static_cast<double>(agreements) / steps));
  EXPECT_LT(max_error, (precision() == Precision::kBf16 ? 0.02 : 0.05) * max_logit)
      << PrecisionName(precision()) << ": max |logit| " << max_logit;
  EXPECT_GE(agreements, steps * 9 / 10) << agreements << " of " << steps << " argmaxes agree";
}

TEST_P(EnginePrecisionTest, ReportsEachPackedLayerOnceWithItsFloatWeight) {
  // The loader drops the float32 pages of what on_packed reports: it must be exactly the layers
  // that run packed (a layer reported but still read in float32 would re-read the file on every
  // step; one not reported keeps its pages resident).
  std::mutex mutex;
  std::multiset<const void*> reported;
  auto engine = GptStepEngine::Create(model_.gpt, precision(), [&](const torch::Tensor& weight) {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(weight.dim(), 2);
    reported.insert(weight.data_ptr());
  });
  ASSERT_TRUE(engine.ok()) << engine.status();
  const int64_t layers = (*engine)->num_layers();
  // Per block key/value/query (one stacked layer), proj, fc1, fc2; the stacked heads; the music
  // embedding except in int8 (kept fp32 there).
  const size_t expected = precision() == Precision::kFp32   ? 0
                          : precision() == Precision::kInt8 ? 4 * layers + 1
                                                            : 4 * layers + 2;
  EXPECT_EQ(reported.size(), expected);
  EXPECT_EQ(std::set<const void*>(reported.begin(), reported.end()).size(), reported.size())
      << "a layer was reported twice";
  auto& attn = *model_.gpt->gpt_base->blocks[0]->as<Block>()->attn;
  auto& fc1 = *model_.gpt->gpt_head->blocks[0]->as<Block>()->mlp[0]->as<torch::nn::Linear>();
  const bool packed = precision() != Precision::kFp32;
  EXPECT_EQ(reported.count(attn.key->weight.data_ptr()), packed ? 1u : 0u);
  EXPECT_EQ(reported.count(fc1.weight.data_ptr()), packed ? 1u : 0u);
  EXPECT_EQ(reported.count(model_.gpt->gpt_base->cond_emb->weight.data_ptr()),
            precision() == Precision::kBf16 ? 1u : 0u);
}

INSTANTIATE_TEST_SUITE_P(Precisions, LowPrecisionEngineTest,
                         ::testing::Values(Precision::kBf16, Precision::kInt8),
                         [](const ::testing::TestParamInfo<Precision>& info) {
                           return std::string(PrecisionName(info.param));
                         });

TEST_F(GptStepEngineTest, CachedStepsMatchRecomputedWindowsAndThePlainForward) {
  std::vector<Stream> cached = {MakeStream(9, 15, 70, 64), MakeStream(10, 3, 70, 64),
                                MakeStream(11, 0, 70, 64)};
  std::vector<Stream> recomputed = {MakeStream(9, 15, 70, 64), MakeStream(10, 3, 70, 64),
                                    MakeStream(11, 0, 70, 64)};
  RunAlone(&cached, 70, /*reuse=*/true);
  RunAlone(&recomputed, 70, /*reuse=*/false);
  for (size_t i = 0; i < cached.size(); ++i) {
    EXPECT_EQ(cached[i].up, recomputed[i].up) << "stream " << i;
    EXPECT_EQ(cached[i].down, recomputed[i].down) << "stream " << i;
    for (size_t k = 0; k < cached[i].logits.size(); ++k) {
      EXPECT_LT((cached[i].logits[k] - recomputed[i].logits[k]).abs().max().item<double>(), 1e-5)
          << i << " " << k;
    }
  }
  // The plain module forward on the last window of stream 0 gives the same logits.
  c10::InferenceMode guard;
  Stream& s = recomputed[0];
  s.up.pop_back();
  s.down.pop_back();
  GptStepInput last = s.Next(false);
  torch::Tensor up =
      torch::from_blob(const_cast<int64_t*>(last.codes_up), {1, last.context}, torch::kLong);
  torch::Tensor down =
      torch::from_blob(const_cast<int64_t*>(last.codes_down), {1, last.context}, torch::kLong);
  torch::Tensor music =
      torch::from_blob(const_cast<float*>(last.music), {1, last.context, 438}, torch::kFloat);
  HeadOutput plain = model_.gpt->forward(up, down, music);
  torch::Tensor expected =
      torch::cat({plain.up[0][last.context - 1], plain.down[0][last.context - 1]});
  EXPECT_LT((expected - s.logits.back()).abs().max().item<double>(), 1e-5);
}

TEST(GptStepEnginePrecisionTest, Bf16WithoutCpuSupportIsRefused) {
  auto config = TinyConfig();
  ASSERT_TRUE(config.ok());
  auto model = InitModel(*config, 7);
  ASSERT_TRUE(model.ok());
  setenv("BAILANDO_CPU_NO_BF16", "1", 1);
  auto engine = GptStepEngine::Create(model->gpt, Precision::kBf16);
  const PrecisionChoice choice = ResolvePrecision(Precision::kBf16);
  unsetenv("BAILANDO_CPU_NO_BF16");
  ASSERT_FALSE(engine.ok());
  EXPECT_EQ(engine.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(choice.effective, Precision::kFp32);
  EXPECT_NE(choice.fallback_reason.find("AVX512-BF16"), std::string::npos)
      << choice.fallback_reason;
}

TEST_F(GptStepEngineTest, RejectsBadInputsWithoutTouchingCaches) {
  Stream s = MakeStream(1, 0, 4, 64);
  GptStepInput in = s.Next(true);
  std::vector<int64_t> bad_codes = {64};
  GptStepInput bad = in;
  bad.codes_up = bad_codes.data();
  EXPECT_FALSE(engine_->Step({bad}).ok());
  GptStepInput too_long = in;
  too_long.context = 30;
  EXPECT_FALSE(engine_->Step({too_long}).ok());
  EXPECT_FALSE(engine_->Step({in, in}).ok()) << "two inputs sharing one cache";
  GptStepInput no_cache = in;
  no_cache.cache = nullptr;
  EXPECT_FALSE(engine_->Step({no_cache}).ok());
  EXPECT_TRUE(s.cache.keys.empty());
  EXPECT_TRUE(engine_->Step({in}).ok());
}

TEST_F(GptStepEngineTest, FusedWeightsLeaveTheModuleUnchanged) {
  // The engine rebinds key/value/query to views of its fused tensor; the module's own forward
  // must still compute what it computed before.
  auto config = TinyConfig();
  auto fresh = InitModel(*config, 7);
  ASSERT_TRUE(fresh.ok());
  torch::NoGradGuard no_grad;
  fresh->gpt->gpt_base->pos_emb.copy_(model_.gpt->gpt_base->pos_emb);
  c10::InferenceMode guard;
  torch::Tensor up = torch::randint(64, {2, 10}, torch::kLong),
                down = torch::randint(64, {2, 10}, torch::kLong);
  torch::Tensor music = torch::randn({2, 10, 438});
  EXPECT_TRUE(torch::equal(fresh->gpt->forward(up, down, music).up,
                           model_.gpt->forward(up, down, music).up));
}

TEST(RowLayoutTest, PlacesRowsInSlotsOfTheirClass) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint8_t> classes(rng() % 60 + 1);
    for (auto& c : classes) c = rng() % 2;
    RowLayout layout = PlanRowLayout(classes);
    std::set<int64_t> used;
    const int64_t full = layout.rows / 12 * 12;
    for (size_t i = 0; i < classes.size(); ++i) {
      const int64_t p = layout.position[i];
      ASSERT_TRUE(p >= 0 && p < layout.rows);
      ASSERT_TRUE(used.insert(p).second) << "two rows in one slot";
      const bool tail = p >= full;
      const uint8_t slot_class = tail ? 1 : ((p % 12) < 6 ? 0 : 1);
      EXPECT_EQ(slot_class, classes[i]);
    }
    EXPECT_LE(layout.rows - full, 3) << "tails longer than 3 rows use other kernels";
    EXPECT_LE(layout.rows, 2 * static_cast<int64_t>(classes.size()) + 12) << "too much padding";
  }
}

TEST(RowStableLinearTest, RowsAreBitStableAtFullModelSizes) {
  // The GEMM shapes of the full AIST++ model: QKV, proj, MLP in / out, heads, cond_emb.
  torch::manual_seed(1);
  const std::vector<std::pair<int64_t, int64_t>> shapes = {{2304, 768}, {768, 768},  {3072, 768},
                                                           {768, 3072}, {1024, 768}, {768, 438}};
  std::mt19937 rng(4);
  for (const auto& [out_features, in_features] : shapes) {
    torch::Tensor w = torch::randn({out_features, in_features}) * 0.02;
    torch::Tensor b = torch::randn({out_features}) * 0.02;
    // A probe row of each class, alone and among random companions at random positions.
    torch::Tensor probe = torch::randn({1, in_features});
    torch::Tensor reference[2];
    for (uint8_t cls = 0; cls < 2; ++cls) {
      RowLayout alone = PlanRowLayout({cls});
      torch::Tensor x = torch::zeros({alone.rows, in_features});
      x[alone.position[0]] = probe[0];
      ThreadCount one(1);
      reference[cls] = RowStableLinear(x, w, b, /*gelu=*/in_features == 768 &&
                                                    out_features == 3072)[alone.position[0]]
                           .clone();
    }
    for (int trial = 0; trial < 12; ++trial) {
      ThreadCount threads(1 + trial % 2);
      std::vector<uint8_t> classes(rng() % 100 + 1);
      for (auto& c : classes) c = rng() % 2;
      const size_t probe_index = rng() % classes.size();
      RowLayout layout = PlanRowLayout(classes);
      torch::Tensor x = torch::randn({layout.rows, in_features});
      x[layout.position[probe_index]] = probe[0];
      torch::Tensor y = RowStableLinear(x, w, b, in_features == 768 && out_features == 3072);
      ASSERT_TRUE(torch::equal(y[layout.position[probe_index]], reference[classes[probe_index]]))
          << out_features << "x" << in_features << " trial " << trial << " rows " << layout.rows;
    }
  }
}

TEST(SkinnyLinearTest, RowsAreBitStableAndCloseToBlas) {
  torch::manual_seed(2);
  std::mt19937 rng(8);
  // Full-model shapes (with the odd K = 438 of cond_emb) and a tiny-model one.
  const std::vector<std::pair<int64_t, int64_t>> shapes = {
      {2304, 768}, {3072, 768}, {768, 3072}, {768, 438}, {192, 48}};
  for (const auto& [out_features, in_features] : shapes) {
    const bool gelu = out_features == 4 * in_features;
    torch::Tensor w = torch::randn({out_features, in_features}) * 0.02;
    torch::Tensor b = torch::randn({out_features}) * 0.02;
    torch::Tensor probe = torch::randn({1, in_features});
    torch::Tensor reference;
    {
      ThreadCount one(1);
      reference = SkinnyLinear(probe, w, b, gelu)[0].clone();
    }
    torch::Tensor blas =
        RowStableLinear(torch::cat({probe, torch::zeros({11, in_features})}), w, b, gelu)[0];
    EXPECT_LT((blas - reference).abs().max().item<double>(), 1e-5)
        << out_features << "x" << in_features;
    for (int trial = 0; trial < 8; ++trial) {
      ThreadCount threads(1 + trial % 2);
      const int64_t rows = 1 + rng() % 40, at = rng() % rows;
      torch::Tensor x = torch::randn({rows, in_features});
      x[at] = probe[0];
      ASSERT_TRUE(torch::equal(SkinnyLinear(x, w, b, gelu)[at], reference))
          << out_features << "x" << in_features << " rows " << rows << " at " << at;
    }
  }
}

TEST(CriticTest, ActorCriticModelsHaveACriticHeadThatRoundTrips) {
  auto config = TinyConfig();
  ASSERT_TRUE(config.ok());
  config->gpt.name = "CrossCondGPT2AC";
  GptPartConfig critic = config->gpt.head;
  critic.n_layer = 1;
  critic.vocab_size_up = critic.vocab_size_down = 1;
  critic.embd_pdrop = critic.resid_pdrop = critic.attn_pdrop = 0.0;
  config->gpt.critic_net = critic;
  ASSERT_TRUE(config->Validate().ok());
  auto model = InitModel(*config, 3);
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_TRUE(model->gpt->has_critic());
  c10::InferenceMode guard;
  torch::Tensor up = torch::randint(64, {2, 12}, torch::kLong),
                down = torch::randint(64, {2, 12}, torch::kLong);
  torch::Tensor music = torch::randn({2, 12, 438});
  torch::Tensor value = model->gpt->Critic(up, down, music);
  EXPECT_EQ(value.sizes(), (c10::IntArrayRef{2, 12, 1}));
  HeadOutput heads =
      model->gpt->critic_net->forward(model->gpt->gpt_base->forward(up, down, music));
  EXPECT_TRUE(torch::equal(value, heads.up + heads.down));

  const std::string dir = std::string(BAILANDO_BINARY_DIR) + "/test-tmp/critic-roundtrip";
  ASSERT_TRUE(SaveModel(*model, dir).ok());
  auto loaded = LoadModel(dir);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_TRUE(torch::equal(loaded->gpt->Critic(up, down, music), value));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace bailando::model
