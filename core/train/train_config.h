// Hyper-parameters of the three training stages: the "training" object of a config file (the same
// file as the model config; the model parser ignores the key). Defaults are the original's YAML
// values (configs/sep_vqvae*.yaml, cc_motion_gpt.yaml, actor_critic.yaml); lengths of training are
// given in iterations or, like the original, in epochs over the stage's windows.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace bailando::train {

// Adam with a step learning-rate schedule (the original's Adam + MultiStepLR).
struct OptimizerConfig {
  double lr = 3e-5;
  std::array<double, 2> betas = {0.5, 0.999};
  double weight_decay = 0.0;
  std::vector<int64_t> lr_milestones;       // iterations at which lr *= lr_gamma
  std::vector<double> lr_milestone_epochs;  // the same in epochs (used when lr_milestones is empty)
  double lr_gamma = 0.1;
};

// How long a stage runs: `iterations` if > 0, else ceil(epochs * steps_per_epoch).
struct ScheduleConfig {
  int64_t iterations = 0;
  double epochs = 0;
  int64_t log_every = 50;          // progress line + train_log.jsonl row every N iterations
  int64_t checkpoint_every = 500;  // resumable checkpoint every N iterations (and at the end)
};

struct VqvaeStageConfig {
  // Phase 1 (sep_vqvae.yaml): both halves, root channels zeroed; the root-velocity decoder trains
  // alongside on the detached quantised latent (it touches no other parameter).
  ScheduleConfig schedule{0, 500, 50, 500};
  OptimizerConfig optimizer{3e-5, {0.5, 0.999}, 0.0, {}, {100, 200}, 0.1};
  int batch_size = 32;
  int window = 240;  // frames (sample_length / data.seq_len)
  int move = 40;     // frames between window starts (move_train)
  double vel = 1.0;  // weight of the L1 velocity term
  double acc = 1.0;  // weight of the L1 acceleration term
  // Phase 2 (sep_vqvae_root.yaml): only decoders_root, memory frozen.
  ScheduleConfig root_schedule{0, 500, 50, 500};  // iterations = epochs = 0 skips phase 2
  OptimizerConfig root_optimizer{5e-5, {0.9, 0.999}, 0.0, {}, {100, 200}, 0.1};
  int root_batch_size = 8;
  int root_move = 8;
  double root_acc = 1.0;  // weight of the L1 term on velocity differences (the root config's acc)
};

struct GptStageConfig {
  ScheduleConfig schedule{0, 500, 50, 500};
  OptimizerConfig optimizer{3e-4, {0.5, 0.999}, 0.0, {}, {250, 400}, 0.1};
  int batch_size = 32;
  int move = 8;  // frames between window starts (8 = one code)
};

struct ActorCriticStageConfig {
  // An epoch = greedy rollouts of the current policy on every training clip's music, then one pass
  // over (windows_per_epoch of) their windows of block_size + 1 codes.
  ScheduleConfig schedule{0, 10, 10, 100};
  OptimizerConfig optimizer{1e-5, {0.5, 0.999}, 0.0, {}, {}, 1.0};
  int batch_size = 128;
  int64_t windows_per_epoch = 0;  // 0 = every window start, as the original
  double gamma = 1.0;             // TD discount
  int critic_iter = 5;  // per cycle: actor_iter actor updates, then critic_iter critic updates
  int actor_iter = 5;
  double pretrain_critic_epochs = 0;  // critic-only epochs first
  // The critic's learning rate is lr x this (1 = the original's one rate for both). A fresh critic
  // must first reach the scale of the returns (about mean reward / (1 - gamma)) before its TD
  // errors say anything about the actions; until then they only push every choice down.
  double critic_lr_scale = 1.0;
  // Rollouts: 0 = greedy (the original); > 0 = codes drawn from softmax(logits / T). Greedy
  // rollouts are deterministic, so the actor only ever sees the choices it already prefers and
  // the TD-weighted cross-entropy can only push them up or down, not find better ones; sampled
  // rollouts let it discover and reinforce choices that land on the beat.
  double rollout_temperature = 0.0;
  double reward_rate = 0.0;  // weight of the facing-consistency term (0 in the original)
  // Two guards against the reward's degenerate optimum (a dancer that barely moves has motion
  // beats everywhere), both 0 = off, the original:
  // - speed_reward_weight w adds -w * max(0, 1 - v / (speed_floor * v_data)) to every step's
  //   reward, where v is the step's mean joint speed (8 frames) and v_data the training dances'
  //   mean joint speed: a step slower than that fraction of the data's pace loses up to w;
  // - kl_weight adds kl_weight * KL(pi || pi_start) to the actor loss, the exact divergence (over
  //   every code, both halves, mean over the window's states) from the policy fine-tuning started
  //   from, which keeps the policy near the dances the GPT learnt.
  double speed_reward_weight = 0.0;
  double speed_floor = 0.75;
  double kl_weight = 0.0;
  // Writes the policy after every epoch to OUT/epochs/epoch_NN (a servable model directory), so
  // that a schedule can be chosen on validation clips afterwards.
  bool epoch_snapshots = false;
  std::string start_codes =
      "data";  // rollout start: "data" (the clip's own first codes) or "config"
};

struct TrainingConfig {
  uint64_t seed = 42;
  VqvaeStageConfig vqvae;
  GptStageConfig gpt;
  ActorCriticStageConfig actor_critic;

  absl::Status Validate() const;
  // Canonical JSON of every field (stable order); stored with checkpoints to refuse resuming a
  // run under a different configuration.
  std::string ToJson() const;

  // Reads the "training" object of a config JSON text (absent: all defaults). Unknown keys are
  // errors (a typo must not silently train with a default); errors name the key path.
  static absl::StatusOr<TrainingConfig> Parse(const std::string& config_json_text);
  static absl::StatusOr<TrainingConfig> ReadFile(const std::string& path);
};

// Iterations of a schedule given the steps of one epoch (0 only when both fields are 0).
int64_t ResolveIterations(const ScheduleConfig& schedule, int64_t steps_per_epoch);
// Milestones in iterations (sorted).
std::vector<int64_t> ResolveMilestones(const OptimizerConfig& optimizer, int64_t steps_per_epoch);
// The learning rate at iteration `step` (0-based) under the step schedule.
double LearningRateAt(const OptimizerConfig& optimizer, const std::vector<int64_t>& milestones,
                      int64_t step);

}  // namespace bailando::train
