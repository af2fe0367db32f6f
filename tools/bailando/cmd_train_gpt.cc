// `bailando train-gpt`: trains the cross-conditional GPT on the memory's codes
// (core/train/gpt_trainer.h).
#include "core/common/status_macros.h"
#include "core/train/gpt_trainer.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class TrainGptCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    run_.AddTo(app);
    data_.AddTo(app, "train");
    app.add_option("--vqvae", vqvae_, "the train-vqvae run folder (a model folder)")->required();
  }

  absl::Status Run() override {
    ASSIGN_OR_RETURN(const StageSetup setup, SetUpStage(run_));
    ASSIGN_OR_RETURN(const train::DataSpec spec, data_.Spec());
    ASSIGN_OR_RETURN(const std::vector<train::DanceClip> clips,
                     LoadClipsForStage(spec, setup.model_config.gpt.block_size + 1));
    return ReportStage(
        "train-gpt", train::TrainGpt(setup.model_config, setup.training, vqvae_, clips, setup.run));
  }

 private:
  RunFlags run_;
  DataOptions data_;
  std::string vqvae_;
};

BAILANDO_REGISTER_COMMAND(TrainGptCommand, "train-gpt",
                          "train the cross-conditional GPT on codes of a trained VQ-VAE");

}  // namespace
}  // namespace bailando::cli
