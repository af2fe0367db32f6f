// `train-vqvae`: the choreographic memory (SepVQVAER) with the original objective, in two phases:
//  1. (configs/sep_vqvae.yaml) both VQ-VAEs on root-relative poses with the root channels zeroed:
//     per half L1 reconstruction + commit * commitment + vel * L1 of velocities + acc * L1 of
//     accelerations, loss = (up + down) / 2; EMA codebooks (mu = l_mu, dead-code restarts). The
//     root-velocity decoder trains alongside on the detached quantised latent: it shares no
//     parameter with the rest, so this is the original's second stage run concurrently;
//  2. (configs/sep_vqvae_root.yaml) only decoders_root, on the frozen memory: L1 of the root
//     velocity + root_acc * L1 of its frame differences.
// Logs loss, reconstruction error in mm, root velocity error, codebook usage and perplexity.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "core/model/model_config.h"
#include "core/train/dance_clip.h"
#include "core/train/run_options.h"
#include "core/train/train_config.h"

namespace bailando::train {

// file_config: the config file's model part (a critic_net, if any, is dropped for this stage).
// The final model (VQ-VAE trained, GPT at its initialisation) goes to run.out_dir.
absl::StatusOr<StageResult> TrainVqvae(const model::ModelConfig& file_config,
                                       const TrainingConfig& training,
                                       const std::vector<DanceClip>& clips, const RunOptions& run);

}  // namespace bailando::train
