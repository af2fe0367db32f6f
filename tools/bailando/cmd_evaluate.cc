// `bailando evaluate`: reconstruction error and the Beat Align Score table on held-out clips
// (core/train/evaluator.h).
#include <iostream>

#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "core/train/evaluator.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class EvaluateCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    data_.AddTo(app, "heldout");
    app.add_option("--vqvae", options_.vqvae_model,
                   "model folder whose VQ-VAE is evaluated (any stage's output)")
        ->required();
    app.add_option("--gpt", options_.gpt_model,
                   "the GPT before actor-critic fine-tuning (train-gpt output)");
    app.add_option("--ac", options_.ac_model,
                   "the GPT after actor-critic fine-tuning (finetune-ac output)");
    app.add_option("--start", options_.start,
                   "start codes of generation: data (each clip's own first codes) | config (the "
                   "model's default)")
        ->check(CLI::IsMember({"data", "config"}))
        ->capture_default_str();
    app.add_option("--seed", options_.seed, "seed of the random codes")->capture_default_str();
    AddThreadsOption(app, &threads_);
    app.add_option("--json", json_path_, "also write the figures as JSON to this file");
  }

  absl::Status Run() override {
    train::SetTrainingThreads(threads_);
    ASSIGN_OR_RETURN(const train::DataSpec spec, data_.Spec());
    ASSIGN_OR_RETURN(const std::vector<train::DanceClip> clips, LoadClipsForStage(spec, 2));
    ASSIGN_OR_RETURN(const train::EvaluationReport report, train::Evaluate(clips, options_));
    std::cout << report.ToText();
    if (!json_path_.empty())
      RETURN_IF_ERROR(WriteFileAtomically(json_path_, report.ToJson() + "\n"));
    return absl::OkStatus();
  }

 private:
  DataOptions data_;
  train::EvaluationOptions options_;
  int threads_ = 0;
  std::string json_path_;
};

BAILANDO_REGISTER_COMMAND(
    EvaluateCommand, "evaluate",
    "held-out reconstruction error (mm) and Beat Align Scores of GT, random, GPT, GPT+AC");

}  // namespace
}  // namespace bailando::cli
