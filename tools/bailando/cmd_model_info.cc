// `bailando model-info`: loads a model folder (validating every tensor) and prints what it is,
// with the precision its GPT runs (--precision, else the config's default) on this CPU.
#include <iostream>

#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class ModelInfoCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--model", dir_, "model folder (config.json + weights.safetensors)")->required();
    precision_.AddTo(app);
  }

  absl::Status Run() override {
    LoadOptions options;
    options.precision = precision_.Value();
    ASSIGN_OR_RETURN(std::shared_ptr<DanceModel> model, DanceModel::Load(dir_, options));
    const ModelInfo& info = model->info();
    ReportPrecisionFallback(info);
    std::cout << "name: " << info.name << "\n"
              << "parameters: " << info.num_parameters << "\n"
              << "codebooks: up " << info.codebook_size_up << ", down " << info.codebook_size_down
              << "\n"
              << "block_size: " << info.block_size << "\n"
              << "frames_per_code: " << info.frames_per_code << "\n"
              << "default_start_codes: " << info.default_start_up << "," << info.default_start_down
              << "\n"
              << "critic: " << (info.has_critic ? "yes" : "no") << "\n"
              << "decode_context_codes: " << model->decode_context_codes() << "\n"
              << "precision: " << model::PrecisionName(info.precision) << "\n";
    return absl::OkStatus();
  }

 private:
  std::string dir_;
  PrecisionOption precision_;
};

BAILANDO_REGISTER_COMMAND(ModelInfoCommand, "model-info",
                          "validate a model folder and print its summary");

}  // namespace
}  // namespace bailando::cli
