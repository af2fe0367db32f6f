// `bailando finetune-ac`: actor-critic fine-tuning of a trained GPT (core/train/actor_critic_trainer.h).
#include "core/train/actor_critic_trainer.h"
#include "tools/bailando/cmd_train_common.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(finetune_ac, "finetune-ac", "actor-critic fine-tuning of a trained GPT with the beat-align reward") {
  bailando::cli::ArgParser parser(
      "finetune-ac", "--config configs/demo.json --model RUN_GPT --data CORPUS --out RUN [--resume] [--iterations N]");
  bailando::cli::AddRunFlags(parser);
  bailando::cli::AddDataFlags(parser, "train");
  parser.AddFlag("model", "the train-gpt run directory (a model directory)");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;
  auto setup = bailando::cli::StageSetupFromFlags(parser);
  if (!setup.ok()) return bailando::cli::FailWith(setup.status());
  auto gpt = parser.String("model");
  if (!gpt.ok()) return bailando::cli::FailWith(gpt.status());
  auto spec = bailando::cli::DataSpecFromFlags(parser);
  if (!spec.ok()) return bailando::cli::FailWith(spec.status());
  auto clips = bailando::cli::LoadClipsForStage(*spec, setup->model_config.gpt.block_size + 1);
  if (!clips.ok()) return bailando::cli::FailWith(clips.status());
  return bailando::cli::FinishStage(
      "finetune-ac", bailando::train::FinetuneActorCritic(setup->model_config, setup->training, *gpt, *clips, setup->run));
}
