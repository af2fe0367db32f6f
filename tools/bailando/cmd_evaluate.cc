// `bailando evaluate`: reconstruction error and the Beat Align Score table on held-out clips
// (core/train/evaluator.h).
#include <fstream>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/train/evaluator.h"
#include "tools/bailando/cmd_train_common.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(evaluate, "evaluate", "held-out reconstruction error (mm) and Beat Align Scores of GT, random, GPT, GPT+AC") {
  bailando::cli::ArgParser parser(
      "evaluate", "--data CORPUS --vqvae DIR [--gpt DIR] [--ac DIR] [--split heldout] [--start data|config] [--json FILE]");
  bailando::cli::AddDataFlags(parser, "heldout");
  parser.AddFlag("vqvae", "model directory whose VQ-VAE is evaluated (any stage's output)");
  parser.AddFlag("gpt", "the GPT before actor-critic fine-tuning (train-gpt output)");
  parser.AddFlag("ac", "the GPT after actor-critic fine-tuning (finetune-ac output)");
  parser.AddFlag("start", "start codes of generation: data (each clip's own first codes) | config (the model's default)",
                 "data");
  parser.AddFlag("seed", "seed of the random codes", "1");
  parser.AddFlag("threads", "LibTorch intra-op threads (0 = all cores)", "0");
  parser.AddFlag("json", "also write the figures as JSON to this file");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;
  bailando::train::EvaluationOptions options;
  auto vqvae = parser.String("vqvae");
  auto start = parser.String("start");
  auto seed = parser.Int("seed");
  auto threads = parser.Int("threads");
  for (const absl::Status& s : {vqvae.status(), start.status(), seed.status(), threads.status()}) {
    if (!s.ok()) return bailando::cli::FailWith(s);
  }
  if (*seed < 0 || *threads < 0 || *threads > 1024) {
    return bailando::cli::FailWith(absl::InvalidArgumentError("--seed and --threads must be small non-negative integers"));
  }
  options.vqvae_model = *vqvae;
  options.start = *start;
  options.seed = static_cast<uint64_t>(*seed);
  if (parser.Has("gpt")) options.gpt_model = *parser.String("gpt");
  if (parser.Has("ac")) options.ac_model = *parser.String("ac");
  bailando::train::SetTrainingThreads(static_cast<int>(*threads));
  auto spec = bailando::cli::DataSpecFromFlags(parser);
  if (!spec.ok()) return bailando::cli::FailWith(spec.status());
  auto clips = bailando::cli::LoadClipsForStage(*spec, 2);
  if (!clips.ok()) return bailando::cli::FailWith(clips.status());
  auto report = bailando::train::Evaluate(*clips, options);
  if (!report.ok()) return bailando::cli::FailWith(report.status());
  std::cout << report->ToText();
  if (parser.Has("json")) {
    const std::string path = *parser.String("json");
    std::ofstream out(path);
    out << report->ToJson() << "\n";
    if (!out) return bailando::cli::FailWith(absl::InternalError(absl::StrCat(path, ": write failed")));
  }
  return bailando::cli::kExitOk;
}
