// The GPT training loop on pre-encoded code sequences.
#include "core/train/gpt_trainer.h"

#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/train/adam.h"
#include "core/train/checkpoint.h"
#include "core/train/clip_codes.h"
#include "core/train/training_model.h"
#include "core/train/window_sampler.h"

namespace bailando::train {
namespace {

constexpr uint64_t kStageTag = 0x475054;  // "GPT"

struct CodeWindow {
  int64_t clip;
  int64_t start;  // first code
};

}  // namespace

absl::StatusOr<StageResult> TrainGpt(const model::ModelConfig& file_config,
                                     const TrainingConfig& training, const std::string& vqvae_dir,
                                     const std::vector<DanceClip>& clips, const RunOptions& run) {
  const GptStageConfig& cfg = training.gpt;
  const uint64_t seed = training.seed;
  ASSIGN_OR_RETURN(model::ModelConfig config, StageModelConfig(file_config, /*with_critic=*/false));
  if (clips.empty()) return absl::InvalidArgumentError("train-gpt: no training clips");
  auto vq_model = LoadStageInput(vqvae_dir, "train-gpt: the VQ-VAE model --vqvae");
  RETURN_IF_ERROR(vq_model.status());
  const int64_t block = config.gpt.block_size;
  const int64_t length = block + 1;  // codes per window

  // Every clip encoded once with the frozen memory.
  std::vector<ClipCodes> codes;
  std::vector<torch::Tensor> music;  // (N, 438) per clip
  std::vector<std::pair<std::string, int64_t>> fingerprint;
  std::map<std::pair<int64_t, int64_t>, int64_t> first_pairs;
  for (const DanceClip& clip : clips) {
    codes.push_back(EncodeClip(*vq_model->vqvae, clip));
    const int64_t n = static_cast<int64_t>(codes.back().up.size());
    if (n != clip.num_music_frames) {
      return absl::InternalError(
          absl::StrCat(clip.name, ": ", n, " codes for ", clip.num_music_frames, " music frames"));
    }
    music.push_back(torch::from_blob(const_cast<float*>(clip.music.data()), {n, kMusicFeatureDim},
                                     torch::kFloat)
                        .clone());
    fingerprint.emplace_back(clip.name, clip.num_frames);
    first_pairs[{codes.back().up[0], codes.back().down[0]}] += 1;
  }
  // The most frequent first code pair (smallest on ties) becomes the model's default start.
  int64_t best = -1;
  for (const auto& [pair, count] : first_pairs) {
    if (count > best) {
      best = count;
      config.default_start_up = pair.first;
      config.default_start_down = pair.second;
    }
  }
  std::vector<CodeWindow> windows;
  const int64_t move = cfg.move / kFramesPerCode;
  for (size_t c = 0; c < codes.size(); ++c) {
    const int64_t n = static_cast<int64_t>(codes[c].up.size());
    for (int64_t s = 0; s + length <= n; s += move) windows.push_back({static_cast<int64_t>(c), s});
  }
  if (windows.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("train-gpt: no clip has ", length, " codes (",
                                                   length * 8, " frames) for one window"));
  }
  WindowSampler sampler(static_cast<int64_t>(windows.size()), cfg.batch_size,
                        MixSeed(seed, kStageTag, 1));
  const int64_t total = run.iterations > 0
                            ? run.iterations
                            : ResolveIterations(cfg.schedule, sampler.steps_per_epoch());
  const std::vector<int64_t> milestones =
      ResolveMilestones(cfg.optimizer, sampler.steps_per_epoch());

  ASSIGN_OR_RETURN(model::BailandoModel m, NewTrainingModel(config, MixSeed(seed, kStageTag, 3)));
  RETURN_IF_ERROR(CopyTensors(*vq_model, &m, "vqvae_").status());
  vq_model = absl::UnknownError("released");
  model::CrossCondGPT2Impl& gpt = *m.gpt;
  auto optimizer = MakeAdam(Parameters(gpt), cfg.optimizer);
  const NamedOptimizers optimizers = {{"gpt", optimizer.get()}};

  CheckpointState expected;
  expected.stage = "gpt";
  expected.seed = seed;
  expected.total_steps = total;
  expected.training_config_json = training.ToJson();
  expected.data_fingerprint = DataFingerprint(fingerprint);
  RETURN_IF_ERROR(PrepareRunDir(run.out_dir, run.resume));
  int64_t step = 0;
  if (run.resume && HasCheckpoint(run.out_dir)) {
    ASSIGN_OR_RETURN(LoadedCheckpoint ckpt, LoadCheckpoint(run.out_dir, &m, optimizers, expected));
    step = ckpt.state.step;
  }
  ProgressMeter progress("train-gpt", step, total, "win", run.log);
  progress.OpenLog(TrainLogPath(run.out_dir));
  progress.Note(absl::StrCat(
      step > 0 ? absl::StrCat("resumed at step ", step) : "start", ": ", clips.size(), " clips, ",
      windows.size(), " windows of ", length, " codes; ", total, " steps (batch ", cfg.batch_size,
      "); default start codes ", config.default_start_up, ",", config.default_start_down,
      " (first codes of ", best, " of ", clips.size(), " clips)"));

  StageResult result;
  result.total_steps = total;
  MetricAccumulator acc;
  int64_t samples = 0;
  gpt.train();  // dropout as configured (embd/resid/attn_pdrop)
  while (step < total) {
    torch::manual_seed(MixSeed(seed, kStageTag, 100 + static_cast<uint64_t>(step)));
    SetLearningRate(*optimizer, LearningRateAt(cfg.optimizer, milestones, step));
    const std::vector<int64_t> batch = sampler.Batch(step);
    const int64_t b = static_cast<int64_t>(batch.size());
    torch::Tensor up = torch::empty({b, length}, torch::kLong),
                  down = torch::empty({b, length}, torch::kLong);
    std::vector<torch::Tensor> cond;
    for (int64_t i = 0; i < b; ++i) {
      const CodeWindow& w = windows[batch[i]];
      std::copy_n(codes[w.clip].up.begin() + w.start, length, up[i].data_ptr<int64_t>());
      std::copy_n(codes[w.clip].down.begin() + w.start, length, down[i].data_ptr<int64_t>());
      cond.push_back(music[w.clip].narrow(0, w.start + 1, block));  // m[s+1 .. s+29]
    }
    torch::Tensor music_batch = torch::stack(cond);  // (B, block, 438)
    Metrics metrics;
    try {
      optimizer->zero_grad();
      model::HeadOutput logits =
          gpt.forward(up.narrow(1, 0, block), down.narrow(1, 0, block), music_batch);
      torch::Tensor target_up = up.narrow(1, 1, block), target_down = down.narrow(1, 1, block);
      torch::Tensor ce_up = torch::nn::functional::cross_entropy(
          logits.up.reshape({-1, logits.up.size(-1)}), target_up.reshape({-1}));
      torch::Tensor ce_down = torch::nn::functional::cross_entropy(
          logits.down.reshape({-1, logits.down.size(-1)}), target_down.reshape({-1}));
      torch::Tensor loss = ce_up + ce_down;
      loss.backward();
      optimizer->step();
      torch::NoGradGuard no_grad;
      const double acc_up =
          (logits.up.argmax(-1) == target_up).to(torch::kFloat).mean().item<double>();
      const double acc_down =
          (logits.down.argmax(-1) == target_down).to(torch::kFloat).mean().item<double>();
      metrics = {{"loss", loss.item<double>()},
                 {"ce_up", ce_up.item<double>()},
                 {"ce_down", ce_down.item<double>()},
                 {"acc_up", 100 * acc_up},
                 {"acc_down", 100 * acc_down}};
    } catch (const c10::Error& e) {
      return absl::InternalError(
          absl::StrCat("train-gpt step ", step, ": ", e.what_without_backtrace()));
    }
    if (!std::isfinite(metrics[0].second)) {
      return absl::InternalError(absl::StrCat("train-gpt: loss is ", metrics[0].second, " at step ",
                                              step, " (diverged; lower the learning rate)"));
    }
    acc.Add(metrics);
    samples += b;
    ++step;
    if (step % cfg.schedule.log_every == 0 || step == total) {
      result.last_metrics = acc.Average();
      progress.Report(step, samples, result.last_metrics);
      acc.Clear();
      samples = 0;
    }
    const bool stop = run.stop_after > 0 && step >= run.stop_after && step < total;
    if (step % cfg.schedule.checkpoint_every == 0 || step == total || stop) {
      gpt.eval();
      absl::Status saved = [&] {
        CheckpointState state = expected;
        state.step = step;
        return SaveCheckpoint(run.out_dir, m, optimizers, {}, state);
      }();
      gpt.train();
      RETURN_IF_ERROR(saved);
    }
    if (stop) {
      return StoppedAfter(step, samples, acc, progress, std::move(result));
    }
  }
  gpt.eval();
  return FinishStage(m, run, step, progress, std::move(result));
}

}  // namespace bailando::train
