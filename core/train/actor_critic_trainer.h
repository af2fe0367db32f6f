// `finetune-ac`: the actor-critic stage (the original's actor_critic.py, the paper's section 3.3
// and supplementary). The GPT model gains a critic_net (config structure_generate.critic_net) that
// reads the frozen gpt_base features; gpt_base and the VQ-VAE stay frozen, dropout is off. Each
// epoch:
//  1. greedy rollouts of the current policy on every training clip's music (start: the clip's own
//     first codes, or the config's default start codes);
//  2. windows of block_size + 1 codes c_0..c_29 of the rollouts (every start, or a seeded sample of
//     windows_per_epoch), in batches. For a window: states s_t = (c_0..c_t, m_1..m_{t+1}),
//     t = 0..28; actions a_t = c_{t+1}, t = 0..27; rewards r_t = DanceReward of c_1..c_28 decoded
//     by the VQ-VAE against the 60 fps beats of their frames; TD errors, actor and critic losses as
//     in actor_critic_loss.h. Per cycle, actor_iter batches update the actor (gpt_head) and then
//     critic_iter batches the critic (critic_net), each with its own Adam.
// Logs the reward, TD error, the losses, and per epoch the rollouts' reward and Beat Align Score.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/model_config.h"
#include "core/train/dance_clip.h"
#include "core/train/run_options.h"
#include "core/train/train_config.h"

namespace bailando::train {

// gpt_dir: a train-gpt output; file_config must have a critic_net and the same VQ-VAE / GPT shapes.
// The final CrossCondGPT2AC model goes to run.out_dir.
absl::StatusOr<StageResult> FinetuneActorCritic(const model::ModelConfig& file_config,
                                                const TrainingConfig& training,
                                                const std::string& gpt_dir,
                                                const std::vector<DanceClip>& clips,
                                                const RunOptions& run);

}  // namespace bailando::train
