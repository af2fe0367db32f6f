// Seeded sampling: the draw rules, and that a sampled dance depends only on (model, music,
// options, seed): not on batch mates, the thread count or how the stream is stepped; greedy stays
// the default.
#include "core/generation/sampling.h"

#include <map>
#include <random>

#include "core/common/field_error.h"
#include "core/generation/dance_model.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/model/test_models.h"
#include "tests/support/status_matchers.h"

namespace bailando {
namespace {

using ::bailando::testing::StatusIs;
using ::testing::HasSubstr;

SamplingOptions Sampled(double temperature, uint64_t seed, int top_k = 0, double top_p = 1.0) {
  SamplingOptions o;
  o.temperature = temperature;
  o.seed = seed;
  o.top_k = top_k;
  o.top_p = top_p;
  return o;
}

TEST(SampleCodeTest, FollowsTheTemperatureTopKAndTopP) {
  const std::vector<float> logits = {0.0f, 2.0f, 1.0f, 2.0f, -1.0f};
  // top_k = 1 and a tiny nucleus both leave the most probable code; ties go to the lower code.
  for (double u : {0.0, 0.5, 0.999}) {
    EXPECT_EQ(SampleCode(logits, Sampled(1.0, 0, 1), u), 1);
    EXPECT_EQ(SampleCode(logits, Sampled(1.0, 0, 0, 0.01), u), 1);
  }
  // top_k = 2: the two codes with logit 2, half each.
  EXPECT_EQ(SampleCode(logits, Sampled(1.0, 0, 2), 0.49), 1);
  EXPECT_EQ(SampleCode(logits, Sampled(1.0, 0, 2), 0.51), 3);
  // The frequencies of many draws follow softmax(logits / T).
  for (double temperature : {0.5, 1.0, 2.0}) {
    std::map<int64_t, int> counts;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
      ++counts[SampleCode(logits, Sampled(temperature, 0), SamplingUniform(7, i, 0))];
    }
    double z = 0;
    for (float l : logits) z += std::exp(l / temperature);
    for (int c = 0; c < 5; ++c) {
      EXPECT_NEAR(counts[c] / static_cast<double>(n), std::exp(logits[c] / temperature) / z, 0.005)
          << "code " << c << " at T " << temperature;
    }
  }
}

TEST(SampleCodeTest, UniformsAreFixedByTheirCounterAndSpreadEvenly) {
  EXPECT_EQ(SamplingUniform(1, 2, 0), SamplingUniform(1, 2, 0));
  EXPECT_NE(SamplingUniform(1, 2, 0), SamplingUniform(1, 2, 1));
  EXPECT_NE(SamplingUniform(1, 2, 0), SamplingUniform(1, 3, 0));
  EXPECT_NE(SamplingUniform(1, 2, 0), SamplingUniform(2, 2, 0));
  double sum = 0;
  for (int i = 0; i < 100000; ++i) {
    const double u = SamplingUniform(3, i, i % 2);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / 100000, 0.5, 0.005);
}

TEST(SampleCodeTest, OptionsAreValidated) {
  EXPECT_OK(ValidateSampling(SamplingOptions{}, 64));
  EXPECT_OK(ValidateSampling(Sampled(0.9, 5, 10, 0.9), 64));
  EXPECT_THAT(ValidateSampling(Sampled(-0.1, 0), 64),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("temperature")));
  EXPECT_THAT(ValidateSampling(Sampled(10.5, 0), 64),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("[0, 10]")));
  EXPECT_THAT(ValidateSampling(Sampled(std::nan(""), 0), 64),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ValidateSampling(Sampled(1, 0, 65), 64),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("top_k = 65")));
  EXPECT_THAT(ValidateSampling(Sampled(1, 0, 0, 0.0), 64),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("top_p")));
  EXPECT_THAT(ValidateSampling(Sampled(1, 0, 0, 1.5), 64),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("top_p")));
  EXPECT_THAT(ValidateSampling(Sampled(0, 0, 5), 64),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("need temperature > 0")));
}

// The field travels beside the message (field_error.h), so the service names it without parsing;
// greedy decoding with a nucleus names top_p, the option that asked for sampling.
TEST(SampleCodeTest, ErrorsNameTheirOptionStructurally) {
  EXPECT_EQ(ErrorField(ValidateSampling(Sampled(-0.1, 0), 64)), "temperature");
  EXPECT_EQ(ErrorField(ValidateSampling(Sampled(1, 0, 65), 64)), "top_k");
  EXPECT_EQ(ErrorField(ValidateSampling(Sampled(1, 0, 0, 1.5), 64)), "top_p");
  EXPECT_EQ(ErrorField(ValidateSampling(Sampled(0, 0, 5), 64)), "top_k");
  EXPECT_EQ(ErrorField(ValidateSampling(Sampled(0, 0, 0, 0.5), 64)), "top_p");
  EXPECT_EQ(ErrorField(ValidateSampling(SamplingOptions{}, 64)), std::nullopt);
}

std::vector<float> Music(int seed, int64_t frames) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> music(static_cast<size_t>(frames * kMusicFeatureDim));
  for (float& v : music) v = normal(rng);
  return music;
}

std::shared_ptr<DanceModel> Load(int threads) {
  LoadOptions options;
  options.intra_op_threads = threads;
  absl::StatusOr<std::shared_ptr<DanceModel>> model =
      DanceModel::Load(testing::TinyRandomModel(3), options);
  EXPECT_OK(model);
  return model.ok() ? *model : nullptr;
}

TEST(SampledGenerationTest, TheDanceDependsOnTheSeedOnly) {
  auto model = Load(0);
  ASSERT_NE(model, nullptr);
  const std::vector<float> music = Music(5, 40);
  SessionOptions greedy;
  ASSERT_OK_AND_ASSIGN(const DanceCodes greedy_codes, model->Generate(music, 40, greedy));
  SessionOptions a, b, c;
  a.sampling = b.sampling = Sampled(1.0, 42, 20, 0.95);
  c.sampling = Sampled(1.0, 43, 20, 0.95);
  ASSERT_OK_AND_ASSIGN(const DanceCodes codes_a, model->Generate(music, 40, a));
  ASSERT_OK_AND_ASSIGN(const DanceCodes codes_b, model->Generate(music, 40, b));
  ASSERT_OK_AND_ASSIGN(const DanceCodes codes_c, model->Generate(music, 40, c));
  EXPECT_EQ(codes_a.up, codes_b.up);
  EXPECT_EQ(codes_a.down, codes_b.down);
  EXPECT_NE(codes_a.up, codes_c.up) << "another seed, another dance";
  EXPECT_NE(codes_a.up, greedy_codes.up) << "sampling is not greedy";
  // Sampling from the single most probable code is greedy decoding.
  SessionOptions top1;
  top1.sampling = Sampled(1.0, 9, 1);
  ASSERT_OK_AND_ASSIGN(const DanceCodes top1_codes, model->Generate(music, 40, top1));
  EXPECT_EQ(top1_codes.up, greedy_codes.up);
  EXPECT_EQ(top1_codes.down, greedy_codes.down);
}

TEST(SampledGenerationTest, BatchMatesThreadsAndStepOrderDoNotChangeASampledDance) {
  auto one = Load(1), two = Load(2);
  ASSERT_NE(one, nullptr);
  ASSERT_NE(two, nullptr);
  const std::vector<float> music = Music(8, 36);
  SessionOptions options;
  options.shift = 15;
  options.sampling = Sampled(0.8, 2026, 0, 0.9);
  ASSERT_OK_AND_ASSIGN(const DanceCodes alone, one->Generate(music, 36, options));
  // The same session stepped in batches with other (greedy and sampled) sessions, music fed in
  // pieces, on the two-thread model.
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<GenerationSession> target, two->NewSession(options));
  std::vector<std::unique_ptr<GenerationSession>> mates;
  for (int k = 0; k < 2; ++k) {
    SessionOptions mate;
    if (k > 0) mate.sampling = Sampled(1.5, k);
    ASSERT_OK_AND_ASSIGN(std::unique_ptr<GenerationSession> s, two->NewSession(mate));
    ASSERT_OK(s->AppendMusic(Music(20 + k, 40)));
    s->EndOfMusic();
    mates.push_back(std::move(s));
  }
  int64_t fed = 0;
  while (!target->Finished()) {
    if (fed < 36) {
      const int64_t n = std::min<int64_t>(7, 36 - fed);
      ASSERT_OK(target->AppendMusic(
          absl::MakeConstSpan(music).subspan(fed * kMusicFeatureDim, n * kMusicFeatureDim)));
      fed += n;
      if (fed == 36) target->EndOfMusic();
    }
    std::vector<GenerationSession*> batch;
    if (target->StepReady()) batch.push_back(target.get());
    for (auto& m : mates) {
      if (m->StepReady() && (target->steps_done() + static_cast<int64_t>(batch.size())) % 2 == 0) {
        batch.push_back(m.get());
      }
    }
    if (!batch.empty()) {
      ASSERT_OK(two->Step(batch));
    }
  }
  EXPECT_EQ(target->codes().up, alone.up);
  EXPECT_EQ(target->codes().down, alone.down);
}

TEST(SampledGenerationTest, BadSamplingOptionsAreRefusedBySessions) {
  auto model = Load(0);
  ASSERT_NE(model, nullptr);
  SessionOptions options;
  options.sampling = Sampled(11, 0);
  EXPECT_THAT(model->NewSession(options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("temperature")));
}

}  // namespace
}  // namespace bailando
