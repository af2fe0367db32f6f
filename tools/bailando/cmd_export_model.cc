// `bailando export-model`: rewrites a (trained) model folder with another weight storage dtype,
// e.g. the F32 finetune-ac output as the F16 model shipped in models/demo/.
#include <iostream>

#include "core/common/status_macros.h"
#include "core/train/model_export.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class ExportModelCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--model", model_, "model folder to export")->required();
    app.add_option("--out", out_,
                   "output model folder (created; its config.json and weights are replaced)")
        ->required();
    AddStorageOption(app, "--storage", &storage_);
    app.add_option("--name", name_, "set the config's name");
  }

  absl::Status Run() override {
    ASSIGN_OR_RETURN(const std::string summary,
                     train::ExportModel(model_, out_, StorageDtype(storage_), name_));
    std::cerr << "exported " << model_ << " -> " << out_ << ": " << summary << "\n";
    return absl::OkStatus();
  }

 private:
  std::string model_, out_, name_;
  std::string storage_ = "f16";
};

BAILANDO_REGISTER_COMMAND(ExportModelCommand, "export-model",
                          "copy a model folder with f32 / f16 / bf16 weight storage");

}  // namespace
}  // namespace bailando::cli
