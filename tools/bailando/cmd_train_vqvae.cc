// `bailando train-vqvae`: trains the choreographic memory (core/train/vqvae_trainer.h).
#include "absl/strings/str_cat.h"
#include "core/train/vqvae_trainer.h"
#include "tools/bailando/cmd_train_common.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(train_vqvae, "train-vqvae", "train the VQ-VAE choreographic memory (SepVQVAER) on dance clips") {
  bailando::cli::ArgParser parser(
      "train-vqvae", "--config configs/demo.json --data CORPUS --out RUN [--resume] [--iterations N] [--storage f16]");
  bailando::cli::AddRunFlags(parser);
  bailando::cli::AddDataFlags(parser, "train");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;
  auto setup = bailando::cli::StageSetupFromFlags(parser);
  if (!setup.ok()) return bailando::cli::FailWith(setup.status());
  auto spec = bailando::cli::DataSpecFromFlags(parser);
  if (!spec.ok()) return bailando::cli::FailWith(spec.status());
  auto clips = bailando::cli::LoadClipsForStage(*spec, setup->training.vqvae.window / 8);
  if (!clips.ok()) return bailando::cli::FailWith(clips.status());
  return bailando::cli::FinishStage(
      "train-vqvae", bailando::train::TrainVqvae(setup->model_config, setup->training, *clips, setup->run));
}
