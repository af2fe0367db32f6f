// The actor-critic fine-tuning loop: rollouts, windows, rewards, alternating actor / critic
// updates.
#include "core/train/actor_critic_trainer.h"

#include <cmath>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/metrics/beat_align_score.h"
#include "core/metrics/motion_beats.h"
#include "core/train/actor_critic_loss.h"
#include "core/train/adam.h"
#include "core/train/checkpoint.h"
#include "core/train/clip_codes.h"
#include "core/train/greedy_sampler.h"
#include "core/train/reward.h"
#include "core/train/training_model.h"
#include "core/train/window_sampler.h"

namespace bailando::train {
namespace {

constexpr uint64_t kStageTag = 0x4143;  // "AC"

struct ClipInput {
  torch::Tensor music;       // (N, 438)
  std::vector<float> beats;  // (8N)
  int64_t start_up = 0, start_down = 0;
};

struct Window {
  int64_t clip, start;  // first code
};

// Rollout monitors: mean per-step reward, Beat Align Score and mean joint speed (m/s) of whole
// decoded rollouts, distinct codes. The speed shows the reward's degenerate optimum: a dancer that
// barely moves has a speed curve full of small local minima, i.e. motion beats near every music
// beat.
Metrics RolloutMetrics(model::SepVQVAERImpl& vqvae, const std::vector<ClipCodes>& rollouts,
                       const std::vector<ClipInput>& inputs, const RewardWeights& weights) {
  double reward = 0, bas = 0, speed = 0;
  int64_t bas_clips = 0;
  std::set<int64_t> up_used, down_used;
  for (size_t i = 0; i < rollouts.size(); ++i) {
    const int64_t n = static_cast<int64_t>(rollouts[i].up.size());
    torch::Tensor up = torch::tensor(rollouts[i].up, torch::kLong).view({1, n});
    torch::Tensor down = torch::tensor(rollouts[i].down, torch::kLong).view({1, n});
    torch::Tensor pose = DecodeCodes(vqvae, up, down).contiguous();  // (1, 8N, 72)
    torch::Tensor beats =
        torch::from_blob(const_cast<float*>(inputs[i].beats.data()), {1, 8 * n}, torch::kFloat);
    reward += DanceReward(pose, beats, weights).mean().item<double>();
    const float root0[3] = {0, 0, 0};
    std::vector<float> world = ModelSpaceToWorldJoints(
        absl::Span<const float>(pose.data_ptr<float>(), static_cast<size_t>(pose.numel())), 8 * n,
        root0);
    metrics::BeatAlignResult r = metrics::DanceBeatAlignScore(world.data(), 8 * n, inputs[i].beats);
    const std::vector<double> frame_speed =
        metrics::MeanJointSpeed(world.data(), 8 * n);  // m per frame
    double clip_speed = 0;
    for (double v : frame_speed) clip_speed += v;
    speed +=
        frame_speed.empty() ? 0.0 : clip_speed / static_cast<double>(frame_speed.size()) * 60.0;
    if (r.defined) {
      bas += r.score;
      ++bas_clips;
    }
    up_used.insert(rollouts[i].up.begin(), rollouts[i].up.end());
    down_used.insert(rollouts[i].down.begin(), rollouts[i].down.end());
  }
  return {{"rollout_reward", reward / static_cast<double>(rollouts.size())},
          {"rollout_bas", bas_clips > 0 ? bas / static_cast<double>(bas_clips) : NAN},
          {"rollout_speed", speed / static_cast<double>(rollouts.size())},
          {"codes_up", static_cast<double>(up_used.size())},
          {"codes_down", static_cast<double>(down_used.size())}};
}

}  // namespace

absl::StatusOr<StageResult> FinetuneActorCritic(const model::ModelConfig& file_config,
                                                const TrainingConfig& training,
                                                const std::string& gpt_dir,
                                                const std::vector<DanceClip>& clips,
                                                const RunOptions& run) {
  const ActorCriticStageConfig& cfg = training.actor_critic;
  const uint64_t seed = training.seed;
  ASSIGN_OR_RETURN(model::ModelConfig config, StageModelConfig(file_config, /*with_critic=*/true));
  if (clips.empty()) return absl::InvalidArgumentError("finetune-ac: no training clips");
  auto source = LoadStageInput(gpt_dir, "finetune-ac: the GPT model --model");
  RETURN_IF_ERROR(source.status());
  config.default_start_up = source->config.default_start_up;
  config.default_start_down = source->config.default_start_down;
  ASSIGN_OR_RETURN(model::BailandoModel m, NewTrainingModel(config, MixSeed(seed, kStageTag, 3)));
  for (const char* prefix : {"vqvae_", "gpt_base.", "gpt_head."}) {
    auto copied = CopyTensors(*source, &m, prefix);
    if (!copied.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "finetune-ac: ", gpt_dir, " does not match the config: ", copied.status().message()));
    }
  }
  // The policy fine-tuning starts from, for the KL term (the base is frozen, so its head on the
  // same base features is that policy).
  model::CrossCondGPTHead start_policy{nullptr};
  if (cfg.kl_weight > 0) {
    start_policy = model::CrossCondGPTHead(config.gpt.head);
    torch::NoGradGuard no_grad;
    const auto from = m.gpt->gpt_head->named_parameters();
    for (auto& item : start_policy->named_parameters()) item.value().copy_(from[item.key()]);
    for (torch::Tensor& p : Parameters(*start_policy)) p.set_requires_grad(false);
    start_policy->eval();
  }
  source = absl::UnknownError("released");
  model::CrossCondGPT2Impl& gpt = *m.gpt;
  model::SepVQVAERImpl& vqvae = *m.vqvae;
  gpt.eval();  // dropout off everywhere (the original's freeze_drop); gradients still flow

  const int64_t block = config.gpt.block_size;  // T' states per window
  const int64_t length = block + 1;             // codes per window
  std::vector<ClipInput> inputs;
  std::vector<std::pair<std::string, int64_t>> fingerprint;
  std::vector<Window> windows;
  double data_speed_sum = 0;  // metres per frame, summed over every frame step of the clips
  int64_t data_speed_steps = 0;
  for (const DanceClip& clip : clips) {
    for (double v : metrics::MeanJointSpeed(clip.joints.data(), clip.num_frames)) {
      data_speed_sum += v;
      ++data_speed_steps;
    }
    if (clip.beat60.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat(clip.name, ": no 60 fps beat column; the reward needs it"));
    }
    ClipInput in;
    in.music = torch::from_blob(const_cast<float*>(clip.music.data()),
                                {clip.num_music_frames, kMusicFeatureDim}, torch::kFloat)
                   .clone();
    in.beats = clip.beat60;
    if (cfg.start_codes == "data") {
      ClipCodes gt = EncodeClip(vqvae, clip);
      in.start_up = gt.up[0];
      in.start_down = gt.down[0];
    } else {
      in.start_up = config.default_start_up;
      in.start_down = config.default_start_down;
    }
    for (int64_t s = 0; s + length <= clip.num_music_frames; ++s)
      windows.push_back({static_cast<int64_t>(inputs.size()), s});
    inputs.push_back(std::move(in));
    fingerprint.emplace_back(clip.name, clip.num_frames);
  }
  const double data_speed = data_speed_steps > 0 ? data_speed_sum / data_speed_steps : 0;
  const RewardWeights weights{cfg.reward_rate, cfg.speed_reward_weight,
                              cfg.speed_floor * data_speed};
  if (cfg.speed_reward_weight > 0 && !(data_speed > 0)) {
    return absl::InvalidArgumentError(
        "finetune-ac: the training dances do not move; the speed floor needs their pace");
  }
  if (windows.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("finetune-ac: no clip has ", length, " music frames for one window"));
  }
  WindowSampler sampler(static_cast<int64_t>(windows.size()), cfg.batch_size,
                        MixSeed(seed, kStageTag, 1));
  const int64_t epoch_windows =
      cfg.windows_per_epoch > 0
          ? std::min<int64_t>(cfg.windows_per_epoch, static_cast<int64_t>(windows.size()))
          : static_cast<int64_t>(windows.size());
  const int64_t steps_per_epoch = std::max<int64_t>(1, epoch_windows / cfg.batch_size);
  const int64_t total =
      run.iterations > 0 ? run.iterations : ResolveIterations(cfg.schedule, steps_per_epoch);
  const std::vector<int64_t> milestones = ResolveMilestones(cfg.optimizer, steps_per_epoch);
  const int64_t pretrain_steps =
      static_cast<int64_t>(std::llround(cfg.pretrain_critic_epochs * steps_per_epoch));

  auto actor_optimizer = MakeAdam(Parameters(*gpt.gpt_head), cfg.optimizer);
  OptimizerConfig critic_config = cfg.optimizer;
  critic_config.lr *= cfg.critic_lr_scale;
  auto critic_optimizer = MakeAdam(Parameters(*gpt.critic_net), critic_config);
  for (torch::Tensor& p : Parameters(*gpt.gpt_base)) p.set_requires_grad(false);
  for (torch::Tensor& p : Parameters(*m.vqvae)) p.set_requires_grad(false);
  const NamedOptimizers optimizers = {{"actor", actor_optimizer.get()},
                                      {"critic", critic_optimizer.get()}};

  CheckpointState expected;
  expected.stage = "actor_critic";
  expected.seed = seed;
  expected.total_steps = total;
  expected.training_config_json = training.ToJson();
  expected.data_fingerprint = DataFingerprint(fingerprint);
  RETURN_IF_ERROR(PrepareRunDir(run.out_dir, run.resume));
  int64_t step = 0;
  std::vector<ClipCodes> rollouts;
  if (run.resume && HasCheckpoint(run.out_dir)) {
    ASSIGN_OR_RETURN(LoadedCheckpoint ckpt, LoadCheckpoint(run.out_dir, &m, optimizers, expected));
    step = ckpt.state.step;
    if (step % steps_per_epoch != 0) {  // mid-epoch: the epoch's rollouts come from the checkpoint
      auto up = ckpt.tensors.find("rollout.up"), down = ckpt.tensors.find("rollout.down");
      if (up == ckpt.tensors.end() || down == ckpt.tensors.end()) {
        return absl::InvalidArgumentError("checkpoint: no rollout codes for the epoch in progress");
      }
      int64_t offset = 0;
      for (const ClipInput& in : inputs) {
        const int64_t n = in.music.size(0);
        if (offset + n > up->second.numel())
          return absl::InvalidArgumentError("checkpoint: rollout codes too short");
        ClipCodes c;
        c.up.assign(up->second.data_ptr<int64_t>() + offset,
                    up->second.data_ptr<int64_t>() + offset + n);
        c.down.assign(down->second.data_ptr<int64_t>() + offset,
                      down->second.data_ptr<int64_t>() + offset + n);
        rollouts.push_back(std::move(c));
        offset += n;
      }
    }
  }
  ProgressMeter progress("finetune-ac", step, total, "win", run.log);
  progress.OpenLog(TrainLogPath(run.out_dir));
  progress.Note(absl::StrCat(
      step > 0 ? absl::StrCat("resumed at step ", step) : "start", ": ", clips.size(), " clips, ",
      windows.size(), " windows of ", length, " codes, ", steps_per_epoch,
      " steps per epoch (batch ", cfg.batch_size, "), ", total, " steps; gamma ", cfg.gamma,
      ", actor/critic ", cfg.actor_iter, "/", cfg.critic_iter, ", reward rate ", cfg.reward_rate,
      ", critic lr x", cfg.critic_lr_scale, ", rollout temperature ", cfg.rollout_temperature,
      ", speed reward ", cfg.speed_reward_weight, " below ", cfg.speed_floor, " x ",
      absl::StrFormat("%.3f", data_speed * kDanceFps), " m/s, KL weight ", cfg.kl_weight));

  auto save = [&](int64_t steps_done) -> absl::Status {
    CheckpointState state = expected;
    state.step = steps_done;
    NamedTensors tensors;
    std::vector<int64_t> up, down;
    for (const ClipCodes& c : rollouts) {
      up.insert(up.end(), c.up.begin(), c.up.end());
      down.insert(down.end(), c.down.begin(), c.down.end());
    }
    tensors.emplace_back("rollout.up", torch::tensor(up, torch::kLong));
    tensors.emplace_back("rollout.down", torch::tensor(down, torch::kLong));
    return SaveCheckpoint(run.out_dir, m, optimizers, tensors, state);
  };
  auto make_rollouts = [&](int64_t epoch, double temperature) {
    torch::manual_seed(MixSeed(seed, kStageTag, 50000 + static_cast<uint64_t>(epoch)));
    std::vector<RolloutRequest> requests;
    for (const ClipInput& in : inputs) {
      requests.push_back(
          {in.music.data_ptr<float>(), in.music.size(0), in.start_up, in.start_down});
    }
    rollouts = GreedyRollouts(gpt, requests, /*max_batch=*/64, temperature);
    gpt.eval();
  };

  StageResult result;
  result.total_steps = total;
  MetricAccumulator acc;
  int64_t samples = 0;
  const int64_t cycle = cfg.actor_iter + cfg.critic_iter;
  while (step < total) {
    const int64_t epoch = step / steps_per_epoch, index = step % steps_per_epoch;
    if (index == 0 || rollouts.empty()) {
      make_rollouts(epoch, cfg.rollout_temperature);
      Metrics rm = RolloutMetrics(vqvae, rollouts, inputs, weights);
      std::string line = absl::StrCat("epoch ", epoch,
                                      cfg.rollout_temperature > 0 ? " sampled" : "", " rollouts:");
      for (const auto& [name, value] : rm)
        absl::StrAppend(&line, " ", name, " ", absl::StrFormat("%.4g", value));
      progress.Note(line);
    }
    torch::manual_seed(MixSeed(seed, kStageTag, 100 + static_cast<uint64_t>(step)));
    const double lr = LearningRateAt(cfg.optimizer, milestones, step);
    SetLearningRate(*actor_optimizer, lr);
    SetLearningRate(*critic_optimizer, lr * cfg.critic_lr_scale);
    const std::vector<int64_t> batch = sampler.BatchOfEpoch(epoch, index);
    const int64_t b = static_cast<int64_t>(batch.size());
    torch::Tensor up = torch::empty({b, length}, torch::kLong),
                  down = torch::empty({b, length}, torch::kLong);
    torch::Tensor beats = torch::empty({b, 8 * (length - 2)});  // frames of codes 1..28
    std::vector<torch::Tensor> cond;
    for (int64_t i = 0; i < b; ++i) {
      const Window& w = windows[batch[i]];
      std::copy_n(rollouts[w.clip].up.begin() + w.start, length, up[i].data_ptr<int64_t>());
      std::copy_n(rollouts[w.clip].down.begin() + w.start, length, down[i].data_ptr<int64_t>());
      cond.push_back(inputs[w.clip].music.narrow(0, w.start + 1, block));  // m_1 .. m_29
      const std::vector<float>& clip_beats = inputs[w.clip].beats;
      float* dst = beats[i].data_ptr<float>();
      for (int64_t f = 0; f < 8 * (length - 2); ++f) {
        // The original pads a window running past the end with the last beat value.
        const int64_t src =
            std::min<int64_t>(8 * (w.start + 1) + f, static_cast<int64_t>(clip_beats.size()) - 1);
        dst[f] = clip_beats[src];
      }
    }
    torch::Tensor music = torch::stack(cond);  // (B, 29, 438)
    const bool actor_step = step >= pretrain_steps && index % cycle < cfg.actor_iter;
    Metrics metrics;
    try {
      torch::Tensor rewards = DanceReward(
          DecodeCodes(vqvae, up.narrow(1, 1, length - 2), down.narrow(1, 1, length - 2)), beats,
          weights);  // (B, 28)
      torch::Tensor features;
      {
        torch::NoGradGuard no_grad;
        features = gpt.gpt_base->forward(up.narrow(1, 0, block), down.narrow(1, 0, block),
                                         music);  // (B, 3*29, C)
      }
      model::HeadOutput critic = gpt.critic_net->forward(features);
      torch::Tensor values = (critic.up + critic.down).squeeze(-1);  // (B, 29): v(s_0) .. v(s_28)
      torch::Tensor td = TdErrors(values, rewards, cfg.gamma);       // (B, 28)
      // The policy's logits at s_0..s_27 predict a_t = c_{t+1}. Causal masking makes them equal to
      // the original's separate forward on the 28-step window, so the base features are shared.
      torch::Tensor actor_loss, actor_ce, kl;
      if (actor_step) {
        actor_optimizer->zero_grad();
        model::HeadOutput logits = gpt.gpt_head->forward(features);
        torch::Tensor lu = logits.up.narrow(1, 0, block - 1),
                      ld = logits.down.narrow(1, 0, block - 1);
        torch::Tensor au = up.narrow(1, 1, block - 1), ad = down.narrow(1, 1, block - 1);
        actor_loss = ActorLoss(lu, ld, au, ad, td);
        if (cfg.kl_weight > 0) {
          model::HeadOutput start;
          {
            torch::NoGradGuard no_grad;
            start = start_policy->forward(features);
          }
          kl = PolicyKl(lu, ld, start.up.narrow(1, 0, block - 1),
                        start.down.narrow(1, 0, block - 1));
          actor_loss = actor_loss + cfg.kl_weight * kl;
        }
        actor_loss.backward();
        actor_optimizer->step();
        torch::NoGradGuard no_grad;
        actor_ce = (0.5 * (StepCrossEntropy(lu, au) + StepCrossEntropy(ld, ad))).mean();
      } else {
        critic_optimizer->zero_grad();
        torch::Tensor loss = CriticLoss(td);
        loss.backward();
        critic_optimizer->step();
      }
      torch::NoGradGuard no_grad;
      metrics = {{"reward", rewards.mean().item<double>()},
                 {"td_mse", td.pow(2).mean().item<double>()},
                 {"value", values.mean().item<double>()}};
      if (actor_step) {
        metrics.emplace_back("actor_loss", actor_loss.item<double>());
        metrics.emplace_back("actor_ce", actor_ce.item<double>());
        if (kl.defined()) metrics.emplace_back("kl", kl.item<double>());
      } else {
        metrics.emplace_back("critic_loss", td.pow(2).mean().item<double>());
      }
    } catch (const c10::Error& e) {
      return absl::InternalError(
          absl::StrCat("finetune-ac step ", step, ": ", e.what_without_backtrace()));
    }
    for (const auto& [name, value] : metrics) {
      if (!std::isfinite(value)) {
        return absl::InternalError(
            absl::StrCat("finetune-ac: ", name, " is ", value, " at step ", step, " (diverged)"));
      }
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
    if (step % cfg.schedule.checkpoint_every == 0 || step == total || stop)
      RETURN_IF_ERROR(save(step));
    if (cfg.epoch_snapshots && step % steps_per_epoch == 0) {
      const std::string dir =
          absl::StrFormat("%s/epochs/epoch_%02d", run.out_dir, step / steps_per_epoch);
      RETURN_IF_ERROR(CheckFinite(m));
      RETURN_IF_ERROR(model::SaveModel(m, dir, run.storage));
      progress.Note(absl::StrCat("epoch ", step / steps_per_epoch, " policy in ", dir));
    }
    if (stop) {
      return StoppedAfter(step, samples, acc, progress, std::move(result));
    }
  }
  // The fine-tuned policy's own rollouts, for the log.
  make_rollouts(0, /*temperature=*/0.0);  // greedy, as served
  Metrics rm = RolloutMetrics(vqvae, rollouts, inputs, weights);
  std::string line = "final greedy rollouts:";
  for (const auto& [name, value] : rm)
    absl::StrAppend(&line, " ", name, " ", absl::StrFormat("%.4g", value));
  progress.Note(line);
  for (const auto& item : rm) result.last_metrics.push_back(item);
  return FinishStage(m, run, step, progress, std::move(result));
}

}  // namespace bailando::train
