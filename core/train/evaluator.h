// `evaluate`: on held-out clips, the choreographic memory's reconstruction error and Bailando's
// Beat Align Score of the ground truth, of the memory's reconstruction, of random codes, and of
// the GPT before and after actor-critic fine-tuning (generated through the serving facade,
// core/generation/dance_model.h, exactly as the service generates).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/train/dance_clip.h"

namespace bailando::train {

struct EvaluationOptions {
  std::string vqvae_model;  // model directory whose VQ-VAE is evaluated (any stage's output)
  std::string gpt_model;    // train-gpt output ("" = skip)
  std::string ac_model;     // finetune-ac output ("" = skip)
  // Generation start codes: "data" (the clip's own first codes, as the original's evaluation) or
  // "config" (the model's default start codes, as the service without start codes).
  std::string start = "data";
  uint64_t seed = 1;  // random codes
};

struct BasRow {
  std::string name;
  double bas = 0;     // mean over clips with music beats
  int64_t clips = 0;  // clips scored
  double motion_beats_per_second = 0;
  double mean_speed = 0;  // mean joint speed, m/s (0 = a statue)
};

struct EvaluationReport {
  int64_t clips = 0;
  double seconds_of_music = 0;
  int64_t music_beats = 0;
  double recon_mm = 0;          // root-relative joints (23), mean Euclidean error
  double root_velocity_mm = 0;  // per frame
  double world_mm = 0;          // all joints, root integrated from the true first position
  std::vector<BasRow> rows;

  std::string ToText() const;  // the table `bailando evaluate` prints
  std::string ToJson() const;
};

absl::StatusOr<EvaluationReport> Evaluate(const std::vector<DanceClip>& clips,
                                          const EvaluationOptions& options);

}  // namespace bailando::train
