// `bailando finetune-ac`: actor-critic fine-tuning of a trained GPT
// (core/train/actor_critic_trainer.h).
#include "core/common/status_macros.h"
#include "core/train/actor_critic_trainer.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class FinetuneAcCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    run_.AddTo(app);
    data_.AddTo(app, "train");
    app.add_option("--model", gpt_, "the train-gpt run folder (a model folder)")->required();
  }

  absl::Status Run() override {
    ASSIGN_OR_RETURN(const StageSetup setup, SetUpStage(run_));
    ASSIGN_OR_RETURN(const train::DataSpec spec, data_.Spec());
    ASSIGN_OR_RETURN(const std::vector<train::DanceClip> clips,
                     LoadClipsForStage(spec, setup.model_config.gpt.block_size + 1));
    return ReportStage("finetune-ac", train::FinetuneActorCritic(setup.model_config, setup.training,
                                                                 gpt_, clips, setup.run));
  }

 private:
  RunFlags run_;
  DataOptions data_;
  std::string gpt_;
};

BAILANDO_REGISTER_COMMAND(FinetuneAcCommand, "finetune-ac",
                          "actor-critic fine-tuning of a trained GPT with the beat-align reward");

}  // namespace
}  // namespace bailando::cli
