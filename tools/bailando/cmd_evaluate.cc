// `bailando evaluate`: Bailando's metrics and the collapse measures of the ground truth, the
// choreographic memory's reconstruction, random codes and any number of generators on corpus
// clips (core/train/evaluator.h), and the demo model's selection rule (--choose).
#include <iostream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "core/train/evaluator.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

// "NAME=DIR" -> a greedy generator.
absl::StatusOr<train::GeneratorSpec> ParseModel(const std::string& text) {
  const size_t eq = text.rfind('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size()) {
    return absl::InvalidArgumentError(absl::StrCat("--model '", text, "': expected NAME=DIR"));
  }
  return train::GeneratorSpec{text.substr(0, eq), text.substr(eq + 1), {}};
}

// "NAME=DIR,TEMPERATURE,TOP_K,TOP_P" -> a sampled generator.
absl::StatusOr<train::GeneratorSpec> ParseSampled(const std::string& text) {
  const size_t eq = text.rfind('=');
  const std::vector<std::string> parts = eq == std::string::npos
                                             ? std::vector<std::string>{}
                                             : absl::StrSplit(text.substr(eq + 1), ',');
  train::GeneratorSpec spec;
  if (eq == 0 || parts.size() != 4 || parts[0].empty() ||
      !absl::SimpleAtod(parts[1], &spec.sampling.temperature) ||
      !absl::SimpleAtoi(parts[2], &spec.sampling.top_k) ||
      !absl::SimpleAtod(parts[3], &spec.sampling.top_p)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--sampled '", text,
        "': expected NAME=DIR,TEMPERATURE,TOP_K,TOP_P (e.g. 'T1=models/demo,1,0,0.9')"));
  }
  if (!(spec.sampling.temperature > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--sampled '", text, "': temperature must be > 0 (use --model for greedy)"));
  }
  spec.name = text.substr(0, eq);
  spec.model_dir = parts[0];
  return spec;
}

class EvaluateCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    data_.AddTo(app, "heldout");
    app.footer(
        "  bailando evaluate --data CORPUS --split heldout --vqvae DIR --gpt DIR --ac DIR \\\n"
        "      [--sampled 'NAME=DIR,T,TOP_K,TOP_P']... [--seeds 3] [--json F] [--dump DIR]\n"
        "  bailando evaluate --data CORPUS --split validation --vqvae DIR --model A=DIR ... \\\n"
        "      --choose chosen.txt     (the demo model's selection rule; first --model = "
        "baseline)");
    app.add_option("--vqvae", options_.vqvae_model,
                   "model folder whose VQ-VAE is evaluated (any stage's output)")
        ->required();
    app.add_option("--gpt", gpt_, "the GPT before actor-critic fine-tuning: a greedy row");
    app.add_option("--ac", ac_, "the GPT after actor-critic fine-tuning: a greedy row");
    app.add_option("--model", models_, "NAME=DIR: a greedy row (repeatable, after --gpt/--ac)");
    app.add_option("--sampled", sampled_,
                   "NAME=DIR,TEMPERATURE,TOP_K,TOP_P: a sampled row, one run per seed "
                   "(repeatable; TOP_K 0 = all codes, TOP_P 1 = all)");
    app.add_option("--seeds", options_.seeds, "runs of the seeded rows (random codes, --sampled)")
        ->check(CLI::Range(1, 100))
        ->capture_default_str();
    app.add_option("--start", options_.start,
                   "start codes of generation: data (each clip's own first codes) | config (the "
                   "model's default)")
        ->check(CLI::IsMember({"data", "config"}))
        ->capture_default_str();
    AddThreadsOption(app, &threads_);
    precision_.AddTo(app);
    app.add_option("--json", json_path_, "also write the figures as JSON to this file");
    app.add_option("--dump", options_.dump_dir,
                   "write every row's dances (and the reference and music) here, for "
                   "`bailando evaluate-motion`");
    app.add_option("--choose", choose_path_,
                   "apply the selection rule to the greedy rows (the first is the baseline) and "
                   "write the chosen model folder to this file");
  }

  absl::Status Run() override {
    train::SetTrainingThreads(threads_);
    if (!gpt_.empty()) options_.generators.push_back({"GPT (before actor-critic)", gpt_, {}});
    if (!ac_.empty()) options_.generators.push_back({"GPT + actor-critic", ac_, {}});
    for (const std::string& m : models_) {
      ASSIGN_OR_RETURN(train::GeneratorSpec spec, ParseModel(m));
      options_.generators.push_back(spec);
    }
    std::vector<train::GeneratorSpec> sampled;
    for (const std::string& m : sampled_) {
      ASSIGN_OR_RETURN(train::GeneratorSpec spec, ParseSampled(m));
      sampled.push_back(spec);
    }
    if (!choose_path_.empty() && options_.generators.empty()) {
      return absl::InvalidArgumentError("--choose needs greedy rows (--gpt, --ac or --model)");
    }
    options_.generators.insert(options_.generators.end(), sampled.begin(), sampled.end());
    ASSIGN_OR_RETURN(const train::DataSpec spec, data_.Spec());
    ASSIGN_OR_RETURN(const std::vector<train::DanceClip> clips, LoadClipsForStage(spec, 2));
    options_.precision = precision_.Value();
    ASSIGN_OR_RETURN(train::EvaluationReport report, train::Evaluate(clips, options_));
    for (const train::MetricRow& row : report.rows) {
      if (!row.precision_fallback_reason.empty()) {
        std::cerr << row.name << ": precision: " << row.precision_fallback_reason << "\n";
      }
    }
    report.split_name = absl::StrCat(spec.dir, " (", spec.split, ")");
    std::cout << report.ToText();
    if (!json_path_.empty())
      RETURN_IF_ERROR(WriteFileAtomically(json_path_, report.ToJson() + "\n"));
    if (!choose_path_.empty()) {
      train::EvaluationReport greedy = report;
      greedy.rows.clear();
      for (const train::MetricRow& row : report.rows) {
        if (!row.seeded || row.model_dir.empty()) greedy.rows.push_back(row);
      }
      ASSIGN_OR_RETURN(const train::Selection chosen,
                       train::ChooseGenerator(greedy, train::SelectionRule{}));
      std::cout << "chosen: " << greedy.rows[chosen.row].model_dir << " (" << chosen.reason
                << ")\n";
      RETURN_IF_ERROR(WriteFileAtomically(choose_path_, greedy.rows[chosen.row].model_dir + "\n"));
    }
    return absl::OkStatus();
  }

 private:
  DataOptions data_;
  train::EvaluationOptions options_;
  std::string gpt_, ac_;
  std::vector<std::string> models_, sampled_;
  int threads_ = 0;
  PrecisionOption precision_;
  std::string json_path_, choose_path_;
};

BAILANDO_REGISTER_COMMAND(EvaluateCommand, "evaluate",
                          "Bailando's metrics (FID, Div, BAS) and collapse measures of GT, "
                          "reconstruction, random codes and generators on corpus clips");

}  // namespace
}  // namespace bailando::cli
