// The two-phase VQ-VAE training loop.
#include "core/train/vqvae_trainer.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/model/vqvae.h"
#include "core/train/adam.h"
#include "core/train/checkpoint.h"
#include "core/train/ema_codebook.h"
#include "core/train/pose_standardizer.h"
#include "core/train/training_model.h"
#include "core/train/window_sampler.h"

namespace bailando::train {
namespace {

constexpr uint64_t kStageTag = 0x565156;  // "VQV"

struct Window {
  int64_t clip;
  int64_t start;  // first frame
};

std::vector<Window> MakeWindows(const std::vector<DanceClip>& clips, int64_t length, int64_t move) {
  std::vector<Window> out;
  for (size_t c = 0; c < clips.size(); ++c) {
    for (int64_t s = 0; s + length <= clips[c].num_frames; s += move)
      out.push_back({static_cast<int64_t>(c), s});
  }
  return out;
}

torch::Tensor ChannelIndex(const int* joints, int count) {
  std::vector<int64_t> channels;
  for (int i = 0; i < count; ++i) {
    for (int c = 0; c < 3; ++c) channels.push_back(3 * joints[i] + c);
  }
  return torch::tensor(channels, torch::kLong);
}

torch::Tensor Diff(const torch::Tensor& x) {  // (B, T, C) -> (B, T-1, C)
  const int64_t t = x.size(1);
  return x.narrow(1, 1, t - 1) - x.narrow(1, 0, t - 1);
}

// Mean Euclidean error per joint, mm: out / target (B, T, 3J).
torch::Tensor JointErrorMm(const torch::Tensor& out, const torch::Tensor& target) {
  const int64_t b = out.size(0), t = out.size(1), j = out.size(2) / 3;
  return (out - target).view({b, t, j, 3}).pow(2).sum(-1).sqrt() * 1000.0;  // (B, T, J)
}

struct HalfResult {
  torch::Tensor loss, recon, vel, acc, commit;
  torch::Tensor output;     // (B, T, C)
  torch::Tensor quantised;  // (B, E, T / 8)
  CodebookStats stats;
};

// One VQ-VAE on its half: x (B, T, C) raw -> the original VQVAE.forward loss, in raw units. The
// network itself works on standardised poses until the standardiser is folded into it.
HalfResult RunHalf(model::VQVAEImpl& vq, EmaCodebook& codebook,
                   const PoseStandardizer& standardizer, const torch::Tensor& x,
                   const VqvaeStageConfig& cfg, double commit_weight) {
  HalfResult r;
  torch::Tensor latent = vq.encoders[0]
                             ->as<model::Encoder>()
                             ->forward(standardizer.Normalize(x).permute({0, 2, 1}))
                             .back();
  EmaCodebook::Result q = codebook.Forward(latent, /*update=*/true);
  r.quantised = q.quantised;
  r.stats = q.stats;
  r.commit = q.commit_loss;
  r.output = standardizer.Denormalize(
      vq.decoders[0]->as<model::Decoder>()->forward(q.quantised).permute({0, 2, 1}));
  r.recon = (r.output - x).abs().mean();
  r.vel = (Diff(r.output) - Diff(x)).abs().mean();
  r.acc = (Diff(Diff(r.output)) - Diff(Diff(x))).abs().mean();
  r.loss = r.recon + commit_weight * r.commit + cfg.vel * r.vel + cfg.acc * r.acc;
  return r;
}

// The root branch: decoders_root on the detached quantised latent vs the root velocity (B, T, 3).
std::pair<torch::Tensor, torch::Tensor> RootLoss(model::VQVAEImpl& down,
                                                 const torch::Tensor& quantised,
                                                 const torch::Tensor& velocity, double root_acc,
                                                 torch::Tensor* error_mm) {
  torch::Tensor out =
      down.decoders_root[0]->as<model::Decoder>()->forward(quantised.detach()).permute({0, 2, 1});
  torch::Tensor l1 = (out - velocity).abs().mean();
  torch::Tensor loss = l1 + root_acc * (Diff(out) - Diff(velocity)).abs().mean();
  *error_mm = JointErrorMm(out.detach(), velocity).mean();
  return {loss, l1};
}

}  // namespace

absl::StatusOr<StageResult> TrainVqvae(const model::ModelConfig& file_config,
                                       const TrainingConfig& training,
                                       const std::vector<DanceClip>& clips, const RunOptions& run) {
  const VqvaeStageConfig& cfg = training.vqvae;
  const uint64_t seed = training.seed;
  ASSIGN_OR_RETURN(model::ModelConfig config, StageModelConfig(file_config, /*with_critic=*/false));
  if (config.up_half.frames_per_code() != kFramesPerCode ||
      config.down_half.frames_per_code() != kFramesPerCode) {
    return absl::InvalidArgumentError(
        "train-vqvae: the VQ-VAEs must have 8 frames per code (60 fps dance, 7.5 fps music)");
  }
  if (cfg.window % config.up_half.frames_per_code() != 0) {
    return absl::InvalidArgumentError(
        "training.vqvae.window must be a multiple of the frames per code");
  }
  if (clips.empty()) return absl::InvalidArgumentError("train-vqvae: no training clips");

  // Model-space poses of every clip, (T, 72), and the per-half standardisation of phase 1's inputs.
  const torch::Tensor up_channels = ChannelIndex(kUpperBodyJoints.data(), kUpperBodyJoints.size());
  const torch::Tensor down_channels =
      ChannelIndex(kLowerBodyJoints.data(), kLowerBodyJoints.size());
  std::vector<torch::Tensor> poses, up_inputs, down_inputs;
  std::vector<std::pair<std::string, int64_t>> fingerprint;
  for (const DanceClip& clip : clips) {
    std::vector<float> pose = WorldToModelSpace(clip.joints, clip.num_frames);
    poses.push_back(
        torch::from_blob(pose.data(), {clip.num_frames, kPoseChannels}, torch::kFloat).clone());
    torch::Tensor relative = poses.back().clone();
    relative.narrow(1, 0, 3).zero_();
    up_inputs.push_back(relative.index_select(1, up_channels));
    down_inputs.push_back(relative.index_select(1, down_channels));
    fingerprint.emplace_back(clip.name, clip.num_frames);
  }
  PoseStandardizer standardizer_up = PoseStandardizer::Fit(up_inputs);
  PoseStandardizer standardizer_down = PoseStandardizer::Fit(down_inputs);
  up_inputs.clear();
  down_inputs.clear();
  const std::vector<Window> windows = MakeWindows(clips, cfg.window, cfg.move);
  const std::vector<Window> root_windows = MakeWindows(clips, cfg.window, cfg.root_move);
  if (windows.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("train-vqvae: no clip has ", cfg.window, " frames for a window"));
  }
  WindowSampler sampler(static_cast<int64_t>(windows.size()), cfg.batch_size,
                        MixSeed(seed, kStageTag, 1));
  WindowSampler root_sampler(static_cast<int64_t>(root_windows.size()), cfg.root_batch_size,
                             MixSeed(seed, kStageTag, 2));
  const int64_t phase1 = run.iterations > 0
                             ? run.iterations
                             : ResolveIterations(cfg.schedule, sampler.steps_per_epoch());
  const int64_t phase2 = ResolveIterations(cfg.root_schedule, root_sampler.steps_per_epoch());
  const int64_t total = phase1 + phase2;
  const std::vector<int64_t> milestones =
      ResolveMilestones(cfg.optimizer, sampler.steps_per_epoch());
  const std::vector<int64_t> root_milestones =
      ResolveMilestones(cfg.root_optimizer, root_sampler.steps_per_epoch());

  ASSIGN_OR_RETURN(model::BailandoModel m, NewTrainingModel(config, MixSeed(seed, kStageTag, 3)));
  model::VQVAEImpl& up = *m.vqvae->vqvae_up;
  model::VQVAEImpl& down = *m.vqvae->vqvae_down;
  EmaCodebook codebook_up(up.bottleneck->level(0), config.up_half.l_mu);
  EmaCodebook codebook_down(down.bottleneck->level(0), config.down_half.l_mu);
  auto memory_optimizer = MakeAdam(
      Parameters({up.encoders.ptr().get(), up.decoders.ptr().get(), down.encoders.ptr().get(),
                  down.decoders.ptr().get(), down.decoders_root.ptr().get()}),
      cfg.optimizer);
  auto root_optimizer = MakeAdam(Parameters(*down.decoders_root), cfg.root_optimizer);
  const NamedOptimizers optimizers = {{"memory", memory_optimizer.get()},
                                      {"root", root_optimizer.get()}};

  CheckpointState expected;
  expected.stage = "vqvae";
  expected.seed = seed;
  expected.total_steps = total;
  expected.training_config_json = training.ToJson();
  expected.data_fingerprint = DataFingerprint(fingerprint);
  RETURN_IF_ERROR(PrepareRunDir(run.out_dir, run.resume));
  // The four convolutions the standardisation lives in until phase 1 ends (then it is folded).
  auto raw_tensors = [&]() -> NamedTensors {
    return {{"raw.up.enc.weight", PoseStandardizer::FirstEncoderConv(up).weight},
            {"raw.up.enc.bias", PoseStandardizer::FirstEncoderConv(up).bias},
            {"raw.up.out.weight", PoseStandardizer::OutputConv(up).weight},
            {"raw.up.out.bias", PoseStandardizer::OutputConv(up).bias},
            {"raw.down.enc.weight", PoseStandardizer::FirstEncoderConv(down).weight},
            {"raw.down.enc.bias", PoseStandardizer::FirstEncoderConv(down).bias},
            {"raw.down.out.weight", PoseStandardizer::OutputConv(down).weight},
            {"raw.down.out.bias", PoseStandardizer::OutputConv(down).bias}};
  };
  bool folded = false;
  auto fold = [&] {
    standardizer_up.Fold(up);
    standardizer_down.Fold(down);
    folded = true;
  };
  int64_t step = 0;
  if (run.resume && HasCheckpoint(run.out_dir)) {
    ASSIGN_OR_RETURN(LoadedCheckpoint ckpt, LoadCheckpoint(run.out_dir, &m, optimizers, expected));
    RETURN_IF_ERROR(codebook_up.RestoreState(ckpt.tensors, "codebook_up."));
    RETURN_IF_ERROR(codebook_down.RestoreState(ckpt.tensors, "codebook_down."));
    step = ckpt.state.step;
    folded = ckpt.state.extra.value("folded", false);
    if (!folded) {  // the checkpoint's model is folded; training continues on the raw parameters
      torch::NoGradGuard no_grad;
      for (auto& [name, tensor] : raw_tensors()) {
        auto it = ckpt.tensors.find(name);
        if (it == ckpt.tensors.end() || it->second.sizes() != tensor.sizes()) {
          return absl::InvalidArgumentError(
              absl::StrCat("checkpoint: no ", name, " of the right shape"));
        }
        tensor.copy_(it->second);
      }
    }
  }
  ProgressMeter progress("train-vqvae", step, total, "win", run.log);
  progress.OpenLog(TrainLogPath(run.out_dir));
  progress.Note(absl::StrCat(step > 0 ? absl::StrCat("resumed at step ", step) : "start", ": ",
                             clips.size(), " clips, ", windows.size(), " windows of ", cfg.window,
                             " frames; phase 1 ", phase1, " steps (batch ", cfg.batch_size,
                             "), phase 2 (root decoder) ", phase2, " steps (batch ",
                             cfg.root_batch_size, "); ", m.num_parameters(), " parameters"));

  auto gather = [&](const std::vector<Window>& all, const std::vector<int64_t>& batch) {
    std::vector<torch::Tensor> rows;
    for (int64_t i : batch) rows.push_back(poses[all[i].clip].narrow(0, all[i].start, cfg.window));
    return torch::stack(rows);  // (B, window, 72) model space
  };
  // The checkpoint's model/ is always the folded (plain, servable) model; before the fold the raw
  // convolutions travel in state.safetensors, and are put back afterwards bit for bit.
  auto save = [&](int64_t steps_done) -> absl::Status {
    CheckpointState state = expected;
    state.step = steps_done;
    state.extra["folded"] = folded;
    NamedTensors tensors = codebook_up.State("codebook_up.");
    for (auto& t : codebook_down.State("codebook_down.")) tensors.push_back(t);
    if (folded) return SaveCheckpoint(run.out_dir, m, optimizers, tensors, state);
    NamedTensors raw = raw_tensors();
    std::vector<torch::Tensor> kept;
    for (auto& [name, tensor] : raw) {
      kept.push_back(tensor.detach().clone());
      tensors.emplace_back(name, kept.back());
    }
    standardizer_up.Fold(up);
    standardizer_down.Fold(down);
    absl::Status saved = SaveCheckpoint(run.out_dir, m, optimizers, tensors, state);
    torch::NoGradGuard no_grad;
    for (size_t i = 0; i < raw.size(); ++i) raw[i].second.copy_(kept[i]);
    return saved;
  };

  StageResult result;
  result.total_steps = total;
  MetricAccumulator acc;
  int64_t samples = 0;
  if (step < phase1)
    progress.Note(
        "phase 1: choreographic memory (both halves) + root decoder on the detached latent");
  while (step < total) {
    const bool memory_phase = step < phase1;
    if (step == phase1 && phase2 > 0)
      progress.Note("phase 2: root-velocity decoder on the frozen memory");
    torch::manual_seed(MixSeed(seed, kStageTag, 100 + static_cast<uint64_t>(step)));
    Metrics metrics;
    try {
      if (memory_phase) {
        SetLearningRate(*memory_optimizer, LearningRateAt(cfg.optimizer, milestones, step));
        torch::Tensor pose = gather(windows, sampler.Batch(step));
        torch::Tensor velocity = pose.narrow(2, 0, 3);
        torch::Tensor relative = pose.clone();
        relative.narrow(2, 0, 3).zero_();  // global_vel False: the memory never sees the root
        torch::Tensor x_up = relative.index_select(2, up_channels);
        torch::Tensor x_down = relative.index_select(2, down_channels);
        memory_optimizer->zero_grad();
        HalfResult ru = RunHalf(up, codebook_up, standardizer_up, x_up, cfg, config.up_half.commit);
        HalfResult rd =
            RunHalf(down, codebook_down, standardizer_down, x_down, cfg, config.down_half.commit);
        torch::Tensor root_mm;
        auto [root_loss, root_l1] = RootLoss(down, rd.quantised, velocity, cfg.root_acc, &root_mm);
        torch::Tensor loss = 0.5 * (ru.loss + rd.loss) + root_loss;
        loss.backward();
        memory_optimizer->step();
        torch::NoGradGuard no_grad;
        // Relative joints: the 15 upper and the 8 non-root lower joints.
        torch::Tensor err_up = JointErrorMm(ru.output, x_up).sum(-1);
        torch::Tensor err_down = JointErrorMm(rd.output, x_down).narrow(2, 1, 8).sum(-1);
        const double recon_mm = ((err_up + err_down) / 23.0).mean().item<double>();
        metrics = {{"loss", loss.item<double>()},
                   {"recon_mm", recon_mm},
                   {"l1", 0.5 * (ru.recon + rd.recon).item<double>()},
                   {"vel", 0.5 * (ru.vel + rd.vel).item<double>()},
                   {"acc", 0.5 * (ru.acc + rd.acc).item<double>()},
                   {"commit", 0.5 * (ru.commit + rd.commit).item<double>()},
                   {"root_mm", root_mm.item<double>()},
                   {"used_up", static_cast<double>(ru.stats.alive)},
                   {"used_down", static_cast<double>(rd.stats.alive)},
                   {"ppl_up", ru.stats.perplexity},
                   {"ppl_down", rd.stats.perplexity}};
        samples += cfg.batch_size;
      } else {
        SetLearningRate(*root_optimizer,
                        LearningRateAt(cfg.root_optimizer, root_milestones, step - phase1));
        torch::Tensor pose = gather(root_windows, root_sampler.Batch(step - phase1));
        torch::Tensor velocity = pose.narrow(2, 0, 3);
        torch::Tensor x_down = pose.index_select(2, down_channels);
        torch::Tensor quantised;
        {
          torch::NoGradGuard no_grad;
          x_down.narrow(2, 0, 3).zero_();
          torch::Tensor latent = down.EncodeLatent(x_down);
          quantised = down.bottleneck->level(0)->Decode(down.bottleneck->level(0)->Encode(latent));
        }
        root_optimizer->zero_grad();
        torch::Tensor root_mm;
        auto [root_loss, root_l1] = RootLoss(down, quantised, velocity, cfg.root_acc, &root_mm);
        root_loss.backward();
        root_optimizer->step();
        metrics = {{"root_loss", root_loss.item<double>()},
                   {"root_l1", root_l1.item<double>()},
                   {"root_mm", root_mm.item<double>()}};
        samples += cfg.root_batch_size;
      }
    } catch (const c10::Error& e) {
      return absl::InternalError(
          absl::StrCat("train-vqvae step ", step, ": ", e.what_without_backtrace()));
    }
    for (const auto& [name, value] : metrics) {
      if (!std::isfinite(value)) {
        return absl::InternalError(absl::StrCat("train-vqvae: ", name, " is ", value, " at step ",
                                                step, " (diverged; lower the learning rate)"));
      }
    }
    acc.Add(metrics);
    ++step;
    if (step == phase1) fold();  // phase 2 and everything after see the plain architecture
    const bool phase_end = step == phase1 || step == total;
    if (step % (memory_phase ? cfg.schedule.log_every : cfg.root_schedule.log_every) == 0 ||
        phase_end) {
      result.last_metrics = acc.Average();
      progress.Report(step, samples, result.last_metrics);
      acc.Clear();
      samples = 0;
    }
    const bool stop = run.stop_after > 0 && step >= run.stop_after && step < total;
    if (step % (memory_phase ? cfg.schedule.checkpoint_every
                             : cfg.root_schedule.checkpoint_every) ==
            0 ||
        step == total || stop) {
      RETURN_IF_ERROR(save(step));
    }
    if (stop) {
      return StoppedAfter(step, samples, acc, progress, std::move(result));
    }
  }
  if (!folded) fold();
  return FinishStage(m, run, step, progress, std::move(result));
}

}  // namespace bailando::train
