// Short runs of the three training stages on a tiny corpus with a tiny model: the losses fall, the
// outputs are model directories the serving facade loads, a run stopped and resumed equals an
// uninterrupted one bit for bit, rollouts equal the serving generator, evaluation runs (also per
// precision), and bad inputs give clear errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/generation/dance_model.h"
#include "core/model/model_io.h"
#include "core/train/actor_critic_trainer.h"
#include "core/train/checkpoint.h"
#include "core/train/clip_codes.h"
#include "core/train/dataset.h"
#include "core/train/evaluator.h"
#include "core/train/gpt_trainer.h"
#include "core/train/greedy_sampler.h"
#include "core/train/training_model.h"
#include "core/train/vqvae_trainer.h"
#include "nlohmann/json.hpp"
#include "tests/train/tiny_corpus.h"

namespace bailando::train {
namespace {

using testing::ScratchDir;
using testing::TinyConfigPath;
using testing::TinyCorpusDir;

// Logged values of `metric` in a run's train_log.jsonl, in order.
std::vector<double> LoggedValues(const std::string& run_dir, const std::string& metric) {
  std::ifstream in(TrainLogPath(run_dir));
  std::vector<double> out;
  std::string line;
  while (std::getline(in, line)) {
    nlohmann::json row = nlohmann::json::parse(line);
    if (row.contains(metric) && row[metric].is_number()) out.push_back(row[metric].get<double>());
  }
  return out;
}

// Every stored tensor of two model directories is bit-identical.
void ExpectSameWeights(const std::string& a, const std::string& b) {
  auto ma = model::LoadModel(a);
  auto mb = model::LoadModel(b);
  ASSERT_TRUE(ma.ok()) << ma.status();
  ASSERT_TRUE(mb.ok()) << mb.status();
  std::map<std::string, torch::Tensor> tb;
  for (auto& [n, t] : model::StoredTensors(*mb)) tb.emplace(n, t);
  for (auto& [n, t] : model::StoredTensors(*ma)) {
    ASSERT_TRUE(tb.count(n)) << n;
    ASSERT_TRUE(torch::equal(t, tb[n]))
        << n << " differs by up to " << (t - tb[n]).abs().max().item<double>();
  }
}

class TrainStages : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto config = model::ModelConfig::ReadFile(TinyConfigPath());
    ASSERT_TRUE(config.ok()) << config.status();
    model_config_ = new model::ModelConfig(*config);
    auto training = TrainingConfig::ReadFile(TinyConfigPath());
    ASSERT_TRUE(training.ok()) << training.status();
    training_ = new TrainingConfig(*training);
    DataSpec spec;
    spec.dir = TinyCorpusDir();
    auto train = LoadClips(spec, 30);
    ASSERT_TRUE(train.ok()) << train.status();
    clips_ = new std::vector<DanceClip>(train->clips);
    spec.split = "heldout";
    auto heldout = LoadClips(spec, 2);
    ASSERT_TRUE(heldout.ok()) << heldout.status();
    heldout_ = new std::vector<DanceClip>(heldout->clips);

    // The reference runs, uninterrupted.
    RunOptions run;
    run.out_dir = vqvae_dir_ = ScratchDir("vqvae");
    auto v = TrainVqvae(*model_config_, *training_, *clips_, run);
    ASSERT_TRUE(v.ok()) << v.status();
    ASSERT_TRUE(v->finished);
    run.out_dir = gpt_dir_ = ScratchDir("gpt");
    auto g = TrainGpt(*model_config_, *training_, vqvae_dir_, *clips_, run);
    ASSERT_TRUE(g.ok()) << g.status();
    run.out_dir = ac_dir_ = ScratchDir("ac");
    auto a = FinetuneActorCritic(*model_config_, *training_, gpt_dir_, *clips_, run);
    ASSERT_TRUE(a.ok()) << a.status();
  }

  static model::ModelConfig* model_config_;
  static TrainingConfig* training_;
  static std::vector<DanceClip>* clips_;
  static std::vector<DanceClip>* heldout_;
  static std::string vqvae_dir_, gpt_dir_, ac_dir_;
};

model::ModelConfig* TrainStages::model_config_ = nullptr;
TrainingConfig* TrainStages::training_ = nullptr;
std::vector<DanceClip>* TrainStages::clips_ = nullptr;
std::vector<DanceClip>* TrainStages::heldout_ = nullptr;
std::string TrainStages::vqvae_dir_, TrainStages::gpt_dir_, TrainStages::ac_dir_;

TEST_F(TrainStages, CorpusClipsAreAligned) {
  ASSERT_EQ(clips_->size(), 2u);
  ASSERT_EQ(heldout_->size(), 1u);
  for (const DanceClip& c : *clips_) {
    EXPECT_EQ(c.num_frames, 8 * c.num_music_frames);
    EXPECT_EQ(c.beat60.size(), static_cast<size_t>(c.num_frames));
    EXPECT_GT(std::count(c.beat60.begin(), c.beat60.end(), 1.0f), 5)
        << c.name << ": the 60 fps beat tracker found no beats";
  }
}

TEST_F(TrainStages, VqvaeLossFallsAndItsOutputsLoad) {
  std::vector<double> loss = LoggedValues(vqvae_dir_, "loss");
  ASSERT_GE(loss.size(), 3u);
  EXPECT_LT(loss.back(), loss.front());
  std::vector<double> recon = LoggedValues(vqvae_dir_, "recon_mm");
  EXPECT_LT(recon.back(), recon.front());
  EXPECT_EQ(LoggedValues(vqvae_dir_, "root_loss").size(), 2u);  // phase 2: 4 steps, logged every 2
  std::vector<double> used = LoggedValues(vqvae_dir_, "used_up");
  ASSERT_FALSE(used.empty());
  EXPECT_GT(used.back(), 1.0);
  // The final model and the last checkpoint hold the same weights, and serving loads both.
  ExpectSameWeights(vqvae_dir_, CheckpointDir(vqvae_dir_) + "/model");
  EXPECT_TRUE(DanceModel::Load(vqvae_dir_).ok());
}

TEST_F(TrainStages, VqvaeResumeEqualsUninterrupted) {
  RunOptions run;
  run.out_dir = ScratchDir("vqvae_resumed");
  run.stop_after = 7;  // inside phase 1
  auto first = TrainVqvae(*model_config_, *training_, *clips_, run);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_FALSE(first->finished);
  EXPECT_EQ(first->steps_done, 7);
  EXPECT_FALSE(std::filesystem::exists(run.out_dir + "/weights.safetensors"));
  run.stop_after = 14;  // inside phase 2
  run.resume = true;
  auto second = TrainVqvae(*model_config_, *training_, *clips_, run);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->steps_done, 14);
  run.stop_after = 0;
  auto third = TrainVqvae(*model_config_, *training_, *clips_, run);
  ASSERT_TRUE(third.ok()) << third.status();
  ASSERT_TRUE(third->finished);
  ExpectSameWeights(vqvae_dir_, run.out_dir);
  // The logged averages agree except for the interval a stop split (it is reported in two parts).
  std::vector<double> a = LoggedValues(vqvae_dir_, "loss"), b = LoggedValues(run.out_dir, "loss");
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), 5u);
  EXPECT_EQ(a[0], b[0]);
  EXPECT_EQ(a[1], b[1]);
  EXPECT_EQ(a[3], b[4]);
}

TEST_F(TrainStages, ResumingWithAnotherSeedOrDataIsRefused) {
  RunOptions run;
  run.out_dir = ScratchDir("vqvae_refused");
  run.stop_after = 2;
  ASSERT_TRUE(TrainVqvae(*model_config_, *training_, *clips_, run).ok());
  run.resume = true;
  TrainingConfig other = *training_;
  other.seed += 1;
  auto seed = TrainVqvae(*model_config_, other, *clips_, run);
  ASSERT_FALSE(seed.ok());
  EXPECT_EQ(seed.status().code(), absl::StatusCode::kFailedPrecondition);
  std::vector<DanceClip> one(clips_->begin(), clips_->begin() + 1);
  auto data = TrainVqvae(*model_config_, *training_, one, run);
  ASSERT_FALSE(data.ok());
  EXPECT_NE(data.status().message().find("training data"), std::string::npos) << data.status();
  // The stage's own section of the training config must match; other stages' sections need not.
  TrainingConfig own = *training_;
  own.vqvae.optimizer.lr *= 2;
  auto lr = TrainVqvae(*model_config_, own, *clips_, run);
  ASSERT_FALSE(lr.ok());
  EXPECT_NE(lr.status().message().find("training config (\"vqvae\")"), std::string::npos)
      << lr.status();
  TrainingConfig later = *training_;
  later.gpt.batch_size += 1;
  run.stop_after = 3;
  auto resumed = TrainVqvae(*model_config_, later, *clips_, run);
  EXPECT_TRUE(resumed.ok()) << resumed.status();
}

TEST_F(TrainStages, GptLossFallsResumesIdenticallyAndSetsStartCodes) {
  std::vector<double> loss = LoggedValues(gpt_dir_, "loss");
  ASSERT_GE(loss.size(), 4u);
  EXPECT_LT(loss.back(), loss.front() - 0.2);
  auto gpt = model::LoadModel(gpt_dir_);
  ASSERT_TRUE(gpt.ok()) << gpt.status();
  EXPECT_FALSE(gpt->gpt->has_critic());
  // The default start codes are a training clip's first codes.
  auto vq = LoadTrainingModel(vqvae_dir_);
  ASSERT_TRUE(vq.ok());
  bool found = false;
  for (const DanceClip& c : *clips_) {
    ClipCodes codes = EncodeClip(*vq->vqvae, c);
    found |= codes.up[0] == gpt->config.default_start_up &&
             codes.down[0] == gpt->config.default_start_down;
  }
  EXPECT_TRUE(found);

  RunOptions run;
  run.out_dir = ScratchDir("gpt_resumed");
  run.stop_after = 10;
  ASSERT_TRUE(TrainGpt(*model_config_, *training_, vqvae_dir_, *clips_, run).ok());
  run.stop_after = 0;
  run.resume = true;
  auto done = TrainGpt(*model_config_, *training_, vqvae_dir_, *clips_, run);
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_TRUE(done->finished);
  ExpectSameWeights(gpt_dir_, run.out_dir);
}

TEST_F(TrainStages, ActorCriticLogsItsSignalsAndResumesIdentically) {
  EXPECT_EQ(LoggedValues(ac_dir_, "reward").size(), 4u);
  EXPECT_EQ(LoggedValues(ac_dir_, "td_mse").size(), 4u);
  EXPECT_FALSE(LoggedValues(ac_dir_, "actor_loss").empty());
  EXPECT_FALSE(LoggedValues(ac_dir_, "critic_loss").empty());
  for (double r : LoggedValues(ac_dir_, "reward")) EXPECT_TRUE(r >= -5.0 && r <= 5.0) << r;
  auto ac = DanceModel::Load(ac_dir_);
  ASSERT_TRUE(ac.ok()) << ac.status();
  EXPECT_TRUE((*ac)->info().has_critic);
  // The frozen parts are untouched: VQ-VAE and gpt_base equal the GPT stage's.
  auto before = model::LoadModel(gpt_dir_);
  auto after = model::LoadModel(ac_dir_);
  ASSERT_TRUE(before.ok() && after.ok());
  std::map<std::string, torch::Tensor> b;
  for (auto& [n, t] : model::StoredTensors(*before)) b.emplace(n, t);
  bool head_changed = false;
  for (auto& [n, t] : model::StoredTensors(*after)) {
    if (n.rfind("critic_net.", 0) == 0) continue;
    if (n.rfind("gpt_head.", 0) == 0) {
      head_changed |= !torch::equal(t, b[n]);
    } else {
      EXPECT_TRUE(torch::equal(t, b[n])) << n << " changed during actor-critic fine-tuning";
    }
  }
  EXPECT_TRUE(head_changed);

  RunOptions run;
  run.out_dir = ScratchDir("ac_resumed");
  run.stop_after = 3;  // mid-epoch: the rollouts come back from the checkpoint
  ASSERT_TRUE(FinetuneActorCritic(*model_config_, *training_, gpt_dir_, *clips_, run).ok());
  run.stop_after = 0;
  run.resume = true;
  auto done = FinetuneActorCritic(*model_config_, *training_, gpt_dir_, *clips_, run);
  ASSERT_TRUE(done.ok()) << done.status();
  ExpectSameWeights(ac_dir_, run.out_dir);
}

TEST_F(TrainStages, RolloutsEqualTheServingGenerator) {
  auto trained = LoadTrainingModel(gpt_dir_);
  ASSERT_TRUE(trained.ok());
  auto serving = DanceModel::Load(gpt_dir_);
  ASSERT_TRUE(serving.ok());
  std::vector<RolloutRequest> requests;
  for (const DanceClip& c : *clips_) requests.push_back({c.music.data(), c.num_music_frames, 3, 5});
  requests.push_back({(*clips_)[0].music.data(), 20, 1, 2});  // a short one in the same batch
  std::vector<ClipCodes> rollouts = GreedyRollouts(*trained->gpt, requests, /*max_batch=*/2);
  for (size_t i = 0; i < requests.size(); ++i) {
    SessionOptions options;
    options.start_up = requests[i].start_up;
    options.start_down = requests[i].start_down;
    auto codes =
        (*serving)->Generate(absl::MakeConstSpan(requests[i].music, requests[i].num_frames * 438),
                             requests[i].num_frames, options);
    ASSERT_TRUE(codes.ok()) << codes.status();
    EXPECT_EQ(rollouts[i].up, codes->up) << "request " << i;
    EXPECT_EQ(rollouts[i].down, codes->down) << "request " << i;
  }
}

TEST_F(TrainStages, SampledRolloutsAreSeededAndExplore) {
  auto trained = LoadTrainingModel(gpt_dir_);
  ASSERT_TRUE(trained.ok());
  std::vector<RolloutRequest> requests;
  for (const DanceClip& c : *clips_) requests.push_back({c.music.data(), c.num_music_frames, 3, 5});
  const std::vector<ClipCodes> greedy = GreedyRollouts(*trained->gpt, requests);
  torch::manual_seed(7);
  const std::vector<ClipCodes> a = GreedyRollouts(*trained->gpt, requests, 64, /*temperature=*/1.0);
  torch::manual_seed(7);
  const std::vector<ClipCodes> b = GreedyRollouts(*trained->gpt, requests, 64, /*temperature=*/1.0);
  int64_t differ = 0, total = 0;
  for (size_t i = 0; i < requests.size(); ++i) {
    EXPECT_EQ(a[i].up, b[i].up);
    EXPECT_EQ(a[i].down, b[i].down);
    ASSERT_EQ(a[i].up.size(), greedy[i].up.size());
    EXPECT_EQ(a[i].up[0], 3);  // the start codes stay
    for (size_t k = 1; k < a[i].up.size(); ++k) {
      differ += (a[i].up[k] != greedy[i].up[k]) + (a[i].down[k] != greedy[i].down[k]);
      total += 2;
    }
  }
  EXPECT_GT(differ, 0) << "sampling at temperature 1 never left the greedy path";
  EXPECT_LT(differ, total);
}

TEST_F(TrainStages, EvaluationReportsEveryRow) {
  EvaluationOptions options;
  options.vqvae_model = vqvae_dir_;
  options.generators = {{"GPT (before actor-critic)", gpt_dir_, {}},
                        {"GPT + actor-critic", ac_dir_, {}},
                        {"sampled", ac_dir_, {.temperature = 1.0, .top_p = 0.9}}};
  options.seeds = 2;
  std::vector<DanceClip> clips = *heldout_;
  clips.push_back(clips[0]);  // the metrics need two clips per set
  clips.back().name += "_copy";
  auto report = Evaluate(clips, options);
  ASSERT_TRUE(report.ok()) << report.status();
  ASSERT_EQ(report->rows.size(), 6u);
  EXPECT_GT(report->recon_mm, 0.0);
  for (const MetricRow& r : report->rows) {
    SCOPED_TRACE(r.name);
    EXPECT_EQ(r.bas.runs, r.seeded ? 2 : 1);
    EXPECT_GE(r.bas.mean, 0.0);
    EXPECT_LE(r.bas.mean, 1.0);
    EXPECT_GE(r.frozen_fraction.mean, 0.0);
    EXPECT_GT(r.speed.mean, 0.0);
    EXPECT_FALSE(std::isnan(r.fid_k.mean));
    EXPECT_FALSE(std::isnan(r.distinct_up.mean));
  }
  const MetricRow& truth = report->rows[0];
  EXPECT_NEAR(truth.fid_k.mean, 0.0, 1e-3);  // the reference against itself
  // The synthetic choreography puts its accents on the beats.
  EXPECT_GT(truth.bas.mean, 0.5) << report->ToText();
  EXPECT_TRUE(report->rows[2].seeded);  // random codes: one run per seed, and they differ
  EXPECT_GT(report->rows[2].fid_k.sd, 0.0);
  EXPECT_NE(report->ToText().find("GPT + actor-critic"), std::string::npos);
  EXPECT_NE(report->ToJson().find("\"frozen_fraction\""), std::string::npos);

  // The selection rule picks one of the greedy generators and says why.
  EvaluationReport greedy = *report;
  greedy.rows.pop_back();
  SelectionRule anything;
  anything.max_frozen_fraction = 1.0;
  anything.speed_tolerance = 1e9;
  auto chosen = ChooseGenerator(greedy, anything);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_TRUE(chosen->row == 3 || chosen->row == 4) << chosen->row;
  EXPECT_FALSE(chosen->reason.empty());
  SelectionRule impossible;
  impossible.speed_tolerance = -1;  // nothing is acceptable: the least frozen generator
  chosen = ChooseGenerator(greedy, impossible);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_NE(chosen->reason.find("no acceptable"), std::string::npos) << chosen->reason;
}

// --precision of `bailando evaluate`: the generators run the asked precision (bf16 on a CPU
// without it, hidden here, runs fp32 with the reason: the same figures as fp32), the rows say
// which, and int8 runs.
TEST_F(TrainStages, EvaluationRunsTheGeneratorsAtTheAskedPrecision) {
  EvaluationOptions options;
  options.vqvae_model = vqvae_dir_;
  options.generators = {{"GPT", gpt_dir_, {}}};
  std::vector<DanceClip> clips = *heldout_;
  clips.push_back(clips[0]);  // the metrics need two clips per set
  clips.back().name += "_copy";
  auto fp32 = Evaluate(clips, options);
  ASSERT_TRUE(fp32.ok()) << fp32.status();
  const MetricRow& fp32_row = fp32->rows.back();
  EXPECT_EQ(fp32_row.precision, model::Precision::kFp32);
  EXPECT_EQ(fp32_row.precision_fallback_reason, "");
  EXPECT_NE(fp32->ToJson().find("\"precision\": \"fp32\""), std::string::npos);

  setenv("BAILANDO_CPU_NO_BF16", "1", 1);
  options.precision = model::Precision::kBf16;
  auto fallback = Evaluate(clips, options);
  unsetenv("BAILANDO_CPU_NO_BF16");
  ASSERT_TRUE(fallback.ok()) << fallback.status();
  const MetricRow& fallback_row = fallback->rows.back();
  EXPECT_EQ(fallback_row.precision, model::Precision::kFp32);
  EXPECT_NE(fallback_row.precision_fallback_reason.find("bf16"), std::string::npos);
  EXPECT_EQ(fallback_row.fid_k.mean, fp32_row.fid_k.mean);
  EXPECT_EQ(fallback_row.bas.mean, fp32_row.bas.mean);
  EXPECT_NE(fallback->ToJson().find("\"precision_fallback_reason\""), std::string::npos);

  options.precision = model::Precision::kInt8;
  auto int8 = Evaluate(clips, options);
  ASSERT_TRUE(int8.ok()) << int8.status();
  EXPECT_EQ(int8->rows.back().precision, model::Precision::kInt8);
  EXPECT_NE(int8->ToText().find("GPT [int8]"), std::string::npos) << int8->ToText();
  EXPECT_NE(int8->ToJson().find("\"precision\": \"int8\""), std::string::npos);
  EXPECT_FALSE(std::isnan(int8->rows.back().fid_k.mean));
}

TEST_F(TrainStages, BadInputsGiveClearErrors) {
  RunOptions run;
  run.out_dir = ScratchDir("bad");
  TrainingConfig long_windows = *training_;
  long_windows.vqvae.window = 8 * 1000;
  auto too_long = TrainVqvae(*model_config_, long_windows, *clips_, run);
  ASSERT_FALSE(too_long.ok());
  EXPECT_NE(too_long.status().message().find("window"), std::string::npos) << too_long.status();

  auto missing = TrainGpt(*model_config_, *training_, run.out_dir + "/nope", *clips_, run);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("--vqvae"), std::string::npos) << missing.status();

  std::vector<DanceClip> no_beats = *clips_;
  no_beats[0].beat60.clear();
  auto beats = FinetuneActorCritic(*model_config_, *training_, gpt_dir_, no_beats, run);
  ASSERT_FALSE(beats.ok());
  EXPECT_NE(beats.status().message().find("beat"), std::string::npos) << beats.status();

  model::ModelConfig no_critic = *model_config_;
  no_critic.gpt.critic_net.reset();
  auto critic = FinetuneActorCritic(no_critic, *training_, gpt_dir_, *clips_, run);
  ASSERT_FALSE(critic.ok());
  EXPECT_NE(critic.status().message().find("critic_net"), std::string::npos) << critic.status();

  model::ModelConfig wider = *model_config_;
  wider.up_half.width = 24;
  auto mismatch = FinetuneActorCritic(wider, *training_, gpt_dir_, *clips_, run);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.status().message().find("configs differ"), std::string::npos)
      << mismatch.status();

  DataSpec spec;
  spec.dir = run.out_dir;  // not a corpus
  EXPECT_FALSE(LoadClips(spec, 2).ok());
}

}  // namespace
}  // namespace bailando::train
