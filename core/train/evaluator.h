// `bailando evaluate`: a model's dances on corpus clips, measured with Bailando's metrics
// (core/metrics: FID_k, FID_g, Div_k, Div_g, Beat Align Score) and the collapse measures (frozen
// fraction, joint speed, distinct codes), against the clips' ground truth. Rows: the ground truth
// itself, the choreographic memory's reconstruction, uniformly random codes, and any number of
// generators (a model directory, greedy or sampled), generated through the serving facade
// (core/generation/dance_model.h) exactly as the service generates. Seeded rows (random codes,
// sampling) run once per seed and report the mean and the spread across seeds.
// ChooseGenerator applies the demo model's selection rule to such a table (docs/training.md).
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/generation/sampling.h"
#include "core/model/precision.h"
#include "core/train/dance_clip.h"

namespace bailando::train {

// One generated row: the model directory and how codes are chosen (temperature 0 = greedy, one
// run; > 0 = one run per seed, SamplingOptions::seed = 1..seeds).
struct GeneratorSpec {
  std::string name;
  std::string model_dir;
  SamplingOptions sampling;
};

struct EvaluationOptions {
  std::string vqvae_model;  // model directory whose VQ-VAE is evaluated (any stage's output)
  std::vector<GeneratorSpec> generators;
  // Generation start codes: "data" (the clip's own first codes, as the original's evaluation) or
  // "config" (the model's default start codes, as the service without start codes).
  std::string start = "data";
  int seeds = 3;  // runs of the seeded rows: random codes and sampled generators
  // The generators' GPT arithmetic (LoadOptions.precision): unset = each model config's default.
  std::optional<model::Precision> precision;
  // When set, every run's dances go to DIR/<row>/[seed_N/]<clip>.npy (+ .codes.npy), the ground
  // truth to DIR/reference/ and links to the clips' audio to DIR/music/, so that
  // `bailando evaluate-motion --generated DIR/<row> --reference DIR/reference --music DIR/music`
  // recomputes a run's figures.
  std::string dump_dir;
};

// A figure over a row's runs: the mean, and the sample standard deviation across runs (0 for a
// single run). NaN when undefined (e.g. no codes).
struct Spread {
  double mean = NAN;
  double sd = 0;
  int runs = 0;
};

struct MetricRow {
  std::string name;
  std::string model_dir;  // generators only
  SamplingOptions sampling;
  bool seeded = false;                // one run per seed
  Spread fid_k, fid_g, div_k, div_g;  // against the ground truth (FID 0 for the truth itself)
  Spread bas;                         // mean over clips with music beats
  Spread speed;                       // mean joint speed, m/s, pooled over every frame step
  Spread frozen_fraction;             // share of 2 s windows slower than 0.1 m/s
  Spread motion_beats_per_second;
  Spread distinct_up, distinct_down;  // codes used per clip (rows with codes)
  // Generators only: the precision the GPT ran (ModelInfo.precision) and, when that is not the
  // one asked for, why (ModelInfo.precision_fallback_reason).
  model::Precision precision = model::Precision::kFp32;
  std::string precision_fallback_reason;
};

struct EvaluationReport {
  std::string split_name = "clips";  // for the text header
  int64_t clips = 0;
  double seconds_of_music = 0;
  int64_t music_beats = 0;
  double recon_mm = 0;          // root-relative joints (23), mean Euclidean error
  double root_velocity_mm = 0;  // per frame
  double world_mm = 0;          // all joints, root integrated from the true first position
  int seeds = 0;
  std::vector<MetricRow> rows;  // ground truth, VQ-VAE reconstruction, random codes, generators

  std::string ToText() const;  // the table `bailando evaluate` prints
  std::string ToJson() const;
};

absl::StatusOr<EvaluationReport> Evaluate(const std::vector<DanceClip>& clips,
                                          const EvaluationOptions& options);

// The demo model's selection rule, on a report of greedy generators whose first generator is the
// baseline (the GPT before actor-critic fine-tuning). A generator is acceptable when its frozen
// fraction is at most `max_frozen_fraction` and its joint speed within `speed_tolerance` of the
// ground truth's (relative). Among acceptable generators with a BAS at least the baseline's and
// FID_k and FID_g at most the baseline's, the highest BAS wins; else the baseline when acceptable;
// else the generator with the lowest frozen fraction (then the closest speed). Returns the
// index into report.rows and a one-line reason.
struct SelectionRule {
  double max_frozen_fraction = 0.0;
  double speed_tolerance = 0.25;
};
struct Selection {
  size_t row = 0;
  std::string reason;
};
absl::StatusOr<Selection> ChooseGenerator(const EvaluationReport& report,
                                          const SelectionRule& rule);

}  // namespace bailando::train
