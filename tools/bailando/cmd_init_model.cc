// `bailando init-model`: writes a seeded, randomly initialised model folder from a config.
#include <iostream>

#include "core/common/status_macros.h"
#include "core/model/model_io.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class InitModelCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--config", config_path_, "model config.json (e.g. configs/cc_motion_gpt.json)")
        ->required();
    app.add_option("--seed", seed_, "random seed (the same seed gives the same weights)")
        ->required()
        ->check(CLI::NonNegativeNumber);
    app.add_option("--out", out_, "model folder to write (created if missing)")->required();
    AddStorageOption(app, "--dtype", &dtype_);
  }

  absl::Status Run() override {
    ASSIGN_OR_RETURN(const model::ModelConfig config, model::ModelConfig::ReadFile(config_path_));
    ASSIGN_OR_RETURN(const model::BailandoModel model, model::InitModel(config, seed_));
    RETURN_IF_ERROR(model::SaveModel(model, out_, StorageDtype(dtype_)));
    std::cerr << "wrote " << out_ << ": " << config.ToString() << "; " << model.num_parameters()
              << " parameters (" << dtype_ << ", seed " << seed_ << ")\n";
    return absl::OkStatus();
  }

 private:
  std::string config_path_, out_;
  uint64_t seed_ = 0;
  std::string dtype_ = "f32";
};

BAILANDO_REGISTER_COMMAND(InitModelCommand, "init-model",
                          "write a randomly initialised model folder (benchmarks, tests)");

}  // namespace
}  // namespace bailando::cli
