// The LibTorch-free facade the service uses: sessions, batched steps (batch and thread
// independence, concurrent callers), input validation, the precision choice (LoadOptions, the
// model config's default, the bf16 fallback), and the streaming decoder.
#include "core/generation/dance_model.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <random>
#include <thread>

#include "absl/strings/match.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/model/precision.h"
#include "gtest/gtest.h"
#include "tests/model/test_models.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

std::vector<float> RandomMusic(int seed, int64_t frames) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> music(static_cast<size_t>(frames * kMusicFeatureDim));
  for (float& v : music) v = normal(rng);
  return music;
}

std::shared_ptr<DanceModel> LoadTiny(int threads = 0) {
  std::string dir = testing::TinyRandomModel(3);
  LoadOptions options;
  options.intra_op_threads = threads;
  auto model = DanceModel::Load(dir, options);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *model : nullptr;
}

TEST(DanceModelTest, InfoDescribesTheModel) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  const ModelInfo& info = model->info();
  EXPECT_EQ(info.name, "bailando-tiny");
  EXPECT_EQ(info.codebook_size_up, 64);
  EXPECT_EQ(info.block_size, 29);
  EXPECT_EQ(info.frames_per_code, 8);
  EXPECT_EQ(info.default_start_up, 19);
  EXPECT_EQ(info.default_start_down, 25);
  EXPECT_GT(info.num_parameters, 100000);
  EXPECT_FALSE(info.has_critic);
  EXPECT_TRUE(absl::StrContains(info.config_json, "\"structure_generate\""));
  EXPECT_GT(model->decode_context_codes(), 0);
}

TEST(DanceModelTest, SessionFollowsTheMusicAndTheWindow) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  auto session = model->NewSession({});
  ASSERT_TRUE(session.ok());
  GenerationSession& s = **session;
  EXPECT_FALSE(s.StepReady());
  EXPECT_EQ(s.codes().up, std::vector<int64_t>{19});
  std::vector<float> music = RandomMusic(1, 40);
  ASSERT_TRUE(s.AppendMusic(absl::MakeConstSpan(music).subspan(0, kMusicFeatureDim)).ok());
  EXPECT_FALSE(s.StepReady()) << "step 0 needs music frame 1";
  ASSERT_TRUE(s.AppendMusic(absl::MakeConstSpan(music).subspan(kMusicFeatureDim)).ok());
  GenerationSession* one[] = {&s};
  for (int64_t k = 0; k < 39; ++k) {
    ASSERT_TRUE(s.StepReady());
    ASSERT_TRUE(model->Step(one).ok());
  }
  EXPECT_FALSE(s.StepReady());
  EXPECT_FALSE(s.Finished());
  s.EndOfMusic();
  EXPECT_TRUE(s.Finished());
  EXPECT_EQ(s.steps_done(), 39);
  EXPECT_EQ(s.codes().up.size(), 40u);
  EXPECT_EQ(s.music_frames(), 40);
  EXPECT_FALSE(s.AppendMusic(absl::MakeConstSpan(music).subspan(0, kMusicFeatureDim)).ok());
  EXPECT_EQ(model->Step(one).code(), absl::StatusCode::kFailedPrecondition);

  SessionOptions shifted;
  shifted.shift = 15;
  auto cyclic = model->NewSession(shifted);
  ASSERT_TRUE(cyclic.ok());
  std::vector<float> long_music = RandomMusic(4, 60);
  ASSERT_TRUE((*cyclic)->AppendMusic(long_music).ok());
  GenerationSession* c[] = {cyclic->get()};
  for (int64_t k = 0; k < 59; ++k) ASSERT_TRUE(model->Step(c).ok());
  EXPECT_EQ((*cyclic)->codes().up.size(), 60u);
}

TEST(DanceModelTest, RejectsBadInput) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  SessionOptions bad_start;
  bad_start.start_up = 64;
  EXPECT_EQ(model->NewSession(bad_start).status().code(), absl::StatusCode::kInvalidArgument);
  bad_start.start_up = -1;
  EXPECT_FALSE(model->NewSession(bad_start).ok());
  SessionOptions bad_shift;
  bad_shift.shift = 29;
  EXPECT_FALSE(model->NewSession(bad_shift).ok());
  bad_shift.shift = -2;
  EXPECT_FALSE(model->NewSession(bad_shift).ok());

  auto session = model->NewSession({});
  ASSERT_TRUE(session.ok());
  std::vector<float> music = RandomMusic(2, 3);
  EXPECT_FALSE((*session)->AppendMusic(absl::MakeConstSpan(music).subspan(0, 437)).ok());
  music[kMusicFeatureDim + 5] = std::nanf("");
  auto status = (*session)->AppendMusic(music);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(status.message(), "frame 1, feature 5")) << status;
  EXPECT_EQ((*session)->music_frames(), 0) << "a rejected append adds nothing";

  GenerationSession* nothing[] = {nullptr};
  EXPECT_FALSE(model->Step(nothing).ok());
  GenerationSession* not_ready[] = {session->get()};
  EXPECT_EQ(model->Step(not_ready).code(), absl::StatusCode::kFailedPrecondition);
  std::vector<float> good = RandomMusic(3, 4);
  ASSERT_TRUE((*session)->AppendMusic(good).ok());
  GenerationSession* twice[] = {session->get(), session->get()};
  EXPECT_FALSE(model->Step(twice).ok());
  auto other_model = LoadTiny();
  GenerationSession* foreign[] = {session->get()};
  EXPECT_FALSE(other_model->Step(foreign).ok()) << "a session of another model";

  EXPECT_FALSE(model->Generate(good, 1, {}).ok()) << "N = 1";
  EXPECT_FALSE(model->Generate(good, 3, {}).ok()) << "size mismatch";
  EXPECT_FALSE(model->DecodeJoints({{1, 2}, {3}}).ok());
  EXPECT_FALSE(model->DecodeJoints({{}, {}}).ok());
  auto out_of_range = model->DecodeJoints({{1, 64}, {3, 4}});
  EXPECT_EQ(out_of_range.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(out_of_range.status().message(), "up code 64 at index 1"))
      << out_of_range.status();
  LoadOptions bad_threads;
  bad_threads.intra_op_threads = -1;
  EXPECT_FALSE(DanceModel::Load(testing::TinyRandomModel(3), bad_threads).ok());
}

// Codes of a stream generated alone with Generate().
DanceCodes Alone(const DanceModel& model, const std::vector<float>& music,
                 const SessionOptions& options);

using model::Precision;

// Sets an environment variable for one scope (CpuHasBf16 reads BAILANDO_CPU_NO_BF16 on every
// call, so a test can hide the CPU's bf16 instructions before a load).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(name_, old_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// A copy of the tiny random model (seed 3) in `dir` whose config.json has `"precision": value`.
std::string TinyModelWithConfigPrecision(const testing::TempDir& dir, const std::string& value) {
  const std::string source = testing::TinyRandomModel(3);
  const std::string out = dir.File("model");
  std::filesystem::copy(source, out, std::filesystem::copy_options::recursive);
  absl::StatusOr<std::string> config = ReadFile(out + "/config.json");
  EXPECT_TRUE(config.ok()) << config.status();
  if (!config.ok()) return out;
  std::string text = *config;
  const size_t brace = text.find('{');
  EXPECT_NE(brace, std::string::npos);
  text.insert(brace + 1, absl::StrCat("\n  \"precision\": \"", value, "\","));
  EXPECT_TRUE(WriteFileAtomically(out + "/config.json", text).ok());
  return out;
}

absl::StatusOr<std::shared_ptr<DanceModel>> LoadWith(const std::string& dir,
                                                     std::optional<Precision> precision) {
  LoadOptions options;
  options.precision = precision;
  return DanceModel::Load(dir, options);
}

TEST(DanceModelPrecisionTest, Fp32IsTheDefault) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->info().precision, Precision::kFp32);
  EXPECT_EQ(model->info().precision_fallback_reason, "");
  ASSERT_OK_AND_ASSIGN(auto explicit_fp32, LoadWith(testing::TinyRandomModel(3), Precision::kFp32));
  EXPECT_EQ(explicit_fp32->info().precision, Precision::kFp32);
  const std::vector<float> music = RandomMusic(21, 40);
  const DanceCodes codes = Alone(*explicit_fp32, music, {});
  EXPECT_EQ(codes.up, Alone(*model, music, {}).up);
  EXPECT_EQ(codes.down, Alone(*model, music, {}).down);
}

// bf16 on a CPU without AVX512-BF16 (hidden here) runs fp32, says why, and gives fp32's codes.
TEST(DanceModelPrecisionTest, Bf16WithoutCpuSupportFallsBackToFp32) {
  ScopedEnv no_bf16("BAILANDO_CPU_NO_BF16", "1");
  ASSERT_FALSE(model::CpuHasBf16());
  auto fp32 = LoadTiny();
  ASSERT_NE(fp32, nullptr);
  ASSERT_OK_AND_ASSIGN(auto bf16, LoadWith(testing::TinyRandomModel(3), Precision::kBf16));
  EXPECT_EQ(bf16->info().precision, Precision::kFp32);
  EXPECT_TRUE(absl::StrContains(bf16->info().precision_fallback_reason, "bf16"))
      << bf16->info().precision_fallback_reason;
  const std::vector<float> music = RandomMusic(22, 45);
  const DanceCodes expected = Alone(*fp32, music, {});
  const DanceCodes got = Alone(*bf16, music, {});
  EXPECT_EQ(got.up, expected.up);
  EXPECT_EQ(got.down, expected.down);
}

// The config's "precision" applies when LoadOptions leave it unset, and LoadOptions override it.
TEST(DanceModelPrecisionTest, TheConfigDefaultAppliesUnlessLoadOptionsSayOtherwise) {
  ScopedEnv no_bf16("BAILANDO_CPU_NO_BF16", "1");
  testing::TempDir dir("config-precision");
  const std::string model_dir = TinyModelWithConfigPrecision(dir, "bf16");
  ASSERT_OK_AND_ASSIGN(auto by_config, LoadWith(model_dir, std::nullopt));
  // The fallback's reason shows that bf16 (the config's) was asked for.
  EXPECT_EQ(by_config->info().precision, Precision::kFp32);
  EXPECT_TRUE(absl::StrContains(by_config->info().precision_fallback_reason, "bf16"))
      << by_config->info().precision_fallback_reason;
  ASSERT_OK_AND_ASSIGN(auto overridden, LoadWith(model_dir, Precision::kFp32));
  EXPECT_EQ(overridden->info().precision, Precision::kFp32);
  EXPECT_EQ(overridden->info().precision_fallback_reason, "");
  EXPECT_TRUE(absl::StrContains(overridden->info().config_json, "\"precision\": \"bf16\""));
}

TEST(DanceModelPrecisionTest, ABadConfigPrecisionIsInvalidArgumentNamingIt) {
  testing::TempDir dir("bad-config-precision");
  const std::string model_dir = TinyModelWithConfigPrecision(dir, "fp16");
  absl::StatusOr<std::shared_ptr<DanceModel>> model = LoadWith(model_dir, Precision::kFp32);
  EXPECT_EQ(model.status().code(), absl::StatusCode::kInvalidArgument) << model.status();
  EXPECT_TRUE(absl::StrContains(model.status().message(), "'precision'")) << model.status();
  EXPECT_TRUE(absl::StrContains(model.status().message(), "fp16")) << model.status();
}

// int8 runs on every CPU (VNNI or the portable loop): it is what runs, generation works, and a
// stream's codes do not depend on its batch mates.
TEST(DanceModelPrecisionTest, Int8RunsAndKeepsTheBatchGuarantee) {
  ASSERT_OK_AND_ASSIGN(auto int8, LoadWith(testing::TinyRandomModel(3), Precision::kInt8));
  EXPECT_EQ(int8->info().precision, Precision::kInt8);
  EXPECT_EQ(int8->info().precision_fallback_reason, "");
  const std::vector<std::vector<float>> music = {RandomMusic(23, 50), RandomMusic(24, 36),
                                                 RandomMusic(25, 44)};
  std::vector<DanceCodes> alone;
  for (const auto& m : music) {
    alone.push_back(Alone(*int8, m, {}));
    ASSERT_EQ(alone.back().up.size(), m.size() / kMusicFeatureDim);
    for (int64_t code : alone.back().up) {
      EXPECT_GE(code, 0);
      EXPECT_LT(code, int8->info().codebook_size_up);
    }
  }
  std::vector<std::unique_ptr<GenerationSession>> sessions;
  for (const auto& m : music) {
    ASSERT_OK_AND_ASSIGN(auto session, int8->NewSession({}));
    ASSERT_OK(session->AppendMusic(m));
    session->EndOfMusic();
    sessions.push_back(std::move(session));
  }
  for (;;) {
    std::vector<GenerationSession*> ready;
    for (auto& s : sessions) {
      if (s->StepReady()) ready.push_back(s.get());
    }
    if (ready.empty()) break;
    ASSERT_OK(int8->Step(ready));
  }
  for (size_t i = 0; i < music.size(); ++i) {
    EXPECT_EQ(sessions[i]->codes().up, alone[i].up) << "stream " << i;
    EXPECT_EQ(sessions[i]->codes().down, alone[i].down) << "stream " << i;
  }

  // The config's default gives the same engine.
  testing::TempDir dir("config-int8");
  ASSERT_OK_AND_ASSIGN(auto by_config,
                       LoadWith(TinyModelWithConfigPrecision(dir, "int8"), std::nullopt));
  EXPECT_EQ(by_config->info().precision, Precision::kInt8);
  EXPECT_EQ(Alone(*by_config, music[0], {}).up, alone[0].up);
}

// bf16 where the CPU has it (this test's branch depends on the machine; both assert).
TEST(DanceModelPrecisionTest, Bf16RunsWhereTheCpuHasIt) {
  ScopedEnv visible("BAILANDO_CPU_NO_BF16", "0");
  ASSERT_OK_AND_ASSIGN(auto bf16, LoadWith(testing::TinyRandomModel(3), Precision::kBf16));
  if (!model::CpuHasBf16()) {
    EXPECT_EQ(bf16->info().precision, Precision::kFp32);
    EXPECT_FALSE(bf16->info().precision_fallback_reason.empty());
    return;
  }
  EXPECT_EQ(bf16->info().precision, Precision::kBf16);
  EXPECT_EQ(bf16->info().precision_fallback_reason, "");
  const std::vector<float> music = RandomMusic(26, 40);
  const DanceCodes codes = Alone(*bf16, music, {});
  EXPECT_EQ(codes.up.size(), 40u);
  EXPECT_EQ(Alone(*bf16, music, {}).up, codes.up) << "deterministic";
}

// Codes of a stream generated alone with Generate().
DanceCodes Alone(const DanceModel& model, const std::vector<float>& music,
                 const SessionOptions& options) {
  auto codes =
      model.Generate(music, static_cast<int64_t>(music.size()) / kMusicFeatureDim, options);
  EXPECT_TRUE(codes.ok()) << codes.status();
  return codes.ok() ? *codes : DanceCodes{};
}

TEST(DanceModelTest, BatchedSessionsGetTheCodesTheyGetAlone) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  struct Spec {
    int shift;
    int64_t frames, join;
  };
  const std::vector<Spec> specs = {{0, 70, 0},  {15, 64, 0},  {0, 50, 5},
                                   {3, 80, 12}, {27, 45, 30}, {0, 33, 31}};
  std::vector<std::vector<float>> music;
  std::vector<DanceCodes> expected;
  std::vector<std::unique_ptr<GenerationSession>> sessions;
  for (size_t i = 0; i < specs.size(); ++i) {
    music.push_back(RandomMusic(50 + static_cast<int>(i), specs[i].frames));
    SessionOptions options;
    options.shift = specs[i].shift;
    options.start_up = static_cast<int64_t>(i * 7 % 64);
    options.start_down = static_cast<int64_t>(i * 11 % 64);
    expected.push_back(Alone(*model, music[i], options));
    auto s = model->NewSession(options);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE((*s)->AppendMusic(music[i]).ok());
    (*s)->EndOfMusic();
    sessions.push_back(std::move(*s));
  }
  for (int64_t tick = 0;; ++tick) {
    std::vector<GenerationSession*> batch;
    for (size_t i = 0; i < sessions.size(); ++i) {
      if (tick >= specs[i].join && sessions[i]->StepReady()) batch.push_back(sessions[i].get());
    }
    if (batch.empty() && tick > 40) break;
    ASSERT_TRUE(model->Step(batch).ok());
  }
  for (size_t i = 0; i < sessions.size(); ++i) {
    EXPECT_TRUE(sessions[i]->Finished());
    EXPECT_EQ(sessions[i]->codes().up, expected[i].up) << "session " << i;
    EXPECT_EQ(sessions[i]->codes().down, expected[i].down) << "session " << i;
  }
}

TEST(DanceModelTest, ThreadCountAndConcurrentCallersDoNotChangeCodes) {
  auto one = LoadTiny(1);
  auto two = LoadTiny(2);
  ASSERT_TRUE(one && two);
  std::vector<std::vector<float>> music = {RandomMusic(70, 60), RandomMusic(71, 45),
                                           RandomMusic(72, 52), RandomMusic(73, 40)};
  std::vector<SessionOptions> options(4);
  options[1].shift = 15;
  options[3].shift = 7;
  std::vector<DanceCodes> expected;
  for (size_t i = 0; i < music.size(); ++i) expected.push_back(Alone(*one, music[i], options[i]));
  for (size_t i = 0; i < music.size(); ++i) {
    DanceCodes with_two = Alone(*two, music[i], options[i]);
    EXPECT_EQ(with_two.up, expected[i].up) << i;
    EXPECT_EQ(with_two.down, expected[i].down) << i;
  }
  // Two worker threads stepping disjoint session sets of the same model at the same time.
  std::vector<DanceCodes> got(music.size());
  auto worker = [&](size_t first) {
    std::vector<std::unique_ptr<GenerationSession>> mine;
    for (size_t i = first; i < first + 2; ++i) {
      auto s = two->NewSession(options[i]);
      ASSERT_TRUE(s.ok());
      ASSERT_TRUE((*s)->AppendMusic(music[i]).ok());
      (*s)->EndOfMusic();
      mine.push_back(std::move(*s));
    }
    while (true) {
      std::vector<GenerationSession*> batch;
      for (auto& s : mine) {
        if (s->StepReady()) batch.push_back(s.get());
      }
      if (batch.empty()) break;
      ASSERT_TRUE(two->Step(batch).ok());
    }
    for (size_t i = 0; i < 2; ++i) got[first + i] = mine[i]->codes();
  };
  std::thread a(worker, 0), b(worker, 2);
  a.join();
  b.join();
  for (size_t i = 0; i < music.size(); ++i) {
    EXPECT_EQ(got[i].up, expected[i].up) << i;
    EXPECT_EQ(got[i].down, expected[i].down) << i;
  }
}

// Max |a - b| over max |b|.
double RelativeDifference(const std::vector<float>& a, const std::vector<float>& b) {
  double diff = 0, scale = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    diff = std::max(diff, static_cast<double>(std::fabs(a[i] - b[i])));
    scale = std::max(scale, static_cast<double>(std::fabs(b[i])));
  }
  return diff / scale;
}

// Feeds `codes` to a streaming decoder in pushes of `chunk` new codes; returns all frames.
std::vector<float> Stream(std::shared_ptr<const DanceModel> model, const DanceCodes& codes,
                          size_t chunk, bool low_latency) {
  auto decoder = StreamingDecoder::Create(model, low_latency);
  EXPECT_TRUE(decoder.ok());
  std::vector<float> joints;
  DanceCodes so_far;
  for (size_t n = 0; n < codes.up.size();) {
    const size_t next = std::min(codes.up.size(), n + chunk);
    so_far.up.assign(codes.up.begin(), codes.up.begin() + next);
    so_far.down.assign(codes.down.begin(), codes.down.begin() + next);
    n = next;
    auto piece = (*decoder)->Push(so_far, /*final=*/false);
    EXPECT_TRUE(piece.ok()) << piece.status();
    EXPECT_EQ(piece->first_frame, static_cast<int64_t>(joints.size() / 72));
    EXPECT_EQ(piece->joints.size(), static_cast<size_t>(piece->num_frames * 72));
    EXPECT_EQ(piece->codes.up.size() * 8, static_cast<size_t>(piece->num_frames));
    joints.insert(joints.end(), piece->joints.begin(), piece->joints.end());
    if (!low_latency) {
      EXPECT_EQ((*decoder)->frames_emitted(),
                std::max<int64_t>(0, static_cast<int64_t>(n) - model->decode_context_codes()) * 8);
    }
  }
  auto last = (*decoder)->Push(so_far, /*final=*/true);
  EXPECT_TRUE(last.ok());
  joints.insert(joints.end(), last->joints.begin(), last->joints.end());
  EXPECT_FALSE((*decoder)->Push(so_far, true).ok()) << "push after the final chunk";
  return joints;
}

TEST(StreamingDecoderTest, ExactModeEqualsTheOfflineDecode) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  std::vector<float> music = RandomMusic(90, 90);
  DanceCodes codes = Alone(*model, music, {});
  auto offline = model->DecodeJoints(codes);
  ASSERT_TRUE(offline.ok());
  for (size_t chunk : {size_t{1}, size_t{4}, size_t{29}, size_t{90}}) {
    std::vector<float> streamed = Stream(model, codes, chunk, /*low_latency=*/false);
    ASSERT_EQ(streamed.size(), offline->size()) << "chunk " << chunk;
    EXPECT_LT(RelativeDifference(streamed, *offline), 1e-5) << "chunk " << chunk;
  }
}

TEST(StreamingDecoderTest, LowLatencyModeEmitsAtOnceAndStaysClose) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  std::vector<float> music = RandomMusic(91, 60);
  DanceCodes codes = Alone(*model, music, {});
  auto offline = model->DecodeJoints(codes);
  ASSERT_TRUE(offline.ok());
  std::vector<float> streamed = Stream(model, codes, 1, /*low_latency=*/true);
  ASSERT_EQ(streamed.size(), offline->size());
  const double difference = RelativeDifference(streamed, *offline);
  // A random model's poses are arbitrary, so only sanity-bound the gap here; docs/model-format.md
  // gives the figure for the full-size model (bench/model).
  EXPECT_GT(difference, 0.0) << "low latency decodes without right context, so it differs";
  EXPECT_LT(difference, 1.0);
  RecordProperty("low_latency_relative_difference", std::to_string(difference));
}

// Low latency, one code per chunk (a live stream that keeps up): each chunk continues from the
// frame that was sent before it, so the step across a code's edge is no larger than the steps
// inside codes (without the blend it was 5x larger on the demo model's dance of a real clip; the
// tiny random model's poses are too erratic to show it).
TEST(StreamingDecoderTest, LowLatencyChunksContinueFromTheFrameSent) {
  absl::StatusOr<std::shared_ptr<DanceModel>> loaded =
      DanceModel::Load(std::string(BAILANDO_SOURCE_DIR) + "/models/demo");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  std::shared_ptr<DanceModel> model = *loaded;
  absl::StatusOr<NpyArray> music_npy =
      ReadNpy(std::string(BAILANDO_SOURCE_DIR) + "/tests/data/features/synth120/features.npy");
  ASSERT_TRUE(music_npy.ok()) << music_npy.status();
  const std::vector<float> music = music_npy->ToFloat();
  DanceCodes codes = Alone(*model, music, {});
  const std::vector<float> streamed = Stream(model, codes, 1, /*low_latency=*/true);
  const int64_t frames = static_cast<int64_t>(streamed.size() / 72);
  double edge = 0, inside = 0;
  int64_t edges = 0, insides = 0;
  for (int64_t f = 0; f + 1 < frames; ++f) {
    double step = 0;  // the largest joint displacement between frames f and f + 1
    for (int j = 0; j < 24; ++j) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = streamed[(f + 1) * 72 + 3 * j + c] - streamed[f * 72 + 3 * j + c];
        d2 += d * d;
      }
      step = std::max(step, std::sqrt(d2));
    }
    ((f + 1) % 8 == 0 ? edge : inside) += step;
    ++((f + 1) % 8 == 0 ? edges : insides);
  }
  edge /= edges;
  inside /= insides;
  RecordProperty("edge_over_inside_step", std::to_string(edge / inside));
  EXPECT_LT(edge, 1.5 * inside) << "code edges " << edge << " m/frame, inside " << inside;
}

TEST(StreamingDecoderTest, RejectsInconsistentInput) {
  auto model = LoadTiny();
  ASSERT_NE(model, nullptr);
  EXPECT_FALSE(StreamingDecoder::Create(nullptr, false).ok());
  auto decoder = StreamingDecoder::Create(model, false);
  ASSERT_TRUE(decoder.ok());
  EXPECT_FALSE((*decoder)->Push({{1, 2}, {1}}, false).ok());
  EXPECT_TRUE((*decoder)->Push({{1, 2, 3}, {1, 2, 3}}, false).ok());
  EXPECT_FALSE((*decoder)->Push({{1, 2}, {1, 2}}, false).ok()) << "the sequence shrank";
  EXPECT_FALSE((*decoder)->Push({{1, 2, 3, 99}, {1, 2, 3, 4}}, true).ok()) << "code out of range";
}

}  // namespace
}  // namespace bailando
