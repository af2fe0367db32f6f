// `bailando train-vqvae`: trains the choreographic memory (core/train/vqvae_trainer.h).
#include "core/common/constants.h"
#include "core/common/status_macros.h"
#include "core/train/vqvae_trainer.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class TrainVqvaeCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    run_.AddTo(app);
    data_.AddTo(app, "train");
  }

  absl::Status Run() override {
    ASSIGN_OR_RETURN(const StageSetup setup, SetUpStage(run_));
    ASSIGN_OR_RETURN(const train::DataSpec spec, data_.Spec());
    ASSIGN_OR_RETURN(const std::vector<train::DanceClip> clips,
                     LoadClipsForStage(spec, setup.training.vqvae.window / kFramesPerCode));
    return ReportStage("train-vqvae",
                       train::TrainVqvae(setup.model_config, setup.training, clips, setup.run));
  }

 private:
  RunFlags run_;
  DataOptions data_;
};

BAILANDO_REGISTER_COMMAND(TrainVqvaeCommand, "train-vqvae",
                          "train the VQ-VAE choreographic memory (SepVQVAER) on dance clips");

}  // namespace
}  // namespace bailando::cli
