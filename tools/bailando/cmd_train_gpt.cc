// `bailando train-gpt`: trains the cross-conditional GPT on the memory's codes (core/train/gpt_trainer.h).
#include "core/train/gpt_trainer.h"
#include "tools/bailando/cmd_train_common.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(train_gpt, "train-gpt", "train the cross-conditional GPT on codes of a trained VQ-VAE") {
  bailando::cli::ArgParser parser(
      "train-gpt", "--config configs/demo.json --vqvae RUN_VQVAE --data CORPUS --out RUN [--resume] [--iterations N]");
  bailando::cli::AddRunFlags(parser);
  bailando::cli::AddDataFlags(parser, "train");
  parser.AddFlag("vqvae", "the train-vqvae run directory (a model directory)");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;
  auto setup = bailando::cli::StageSetupFromFlags(parser);
  if (!setup.ok()) return bailando::cli::FailWith(setup.status());
  auto vqvae = parser.String("vqvae");
  if (!vqvae.ok()) return bailando::cli::FailWith(vqvae.status());
  auto spec = bailando::cli::DataSpecFromFlags(parser);
  if (!spec.ok()) return bailando::cli::FailWith(spec.status());
  auto clips = bailando::cli::LoadClipsForStage(*spec, setup->model_config.gpt.block_size + 1);
  if (!clips.ok()) return bailando::cli::FailWith(clips.status());
  return bailando::cli::FinishStage(
      "train-gpt", bailando::train::TrainGpt(setup->model_config, setup->training, *vqvae, *clips, setup->run));
}
