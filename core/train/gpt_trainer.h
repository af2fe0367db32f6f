// `train-gpt`: the cross-conditional GPT on code sequences of the trained (frozen) VQ-VAE. Each
// clip is encoded once; a window is block_size + 1 = 30 codes c[s..s+29] with music m[s..s+29],
// and, as the original's mc_gpt_all.py aligns them, the GPT reads codes c[s..s+28] with music
// m[s+1..s+29] and predicts c[s+1..s+29]: loss = CE(up) + CE(down), each averaged over the window.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/model_config.h"
#include "core/train/dance_clip.h"
#include "core/train/run_options.h"
#include "core/train/train_config.h"

namespace bailando::train {

// vqvae_dir: a train-vqvae output (its VQ-VAE is used, its GPT replaced by a fresh one built from
// file_config, whose VQ-VAE part must equal the directory's). The final model (VQ-VAE + trained
// CrossCondGPT2) goes to run.out_dir; its default start codes become the most frequent first code
// pair of the training clips (the original's AIST++ demo uses 423, 12).
absl::StatusOr<StageResult> TrainGpt(const model::ModelConfig& file_config,
                                     const TrainingConfig& training, const std::string& vqvae_dir,
                                     const std::vector<DanceClip>& clips, const RunOptions& run);

}  // namespace bailando::train
