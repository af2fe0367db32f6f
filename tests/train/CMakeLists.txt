# Training: unit tests of the metrics, rewards, losses, codebook, config and readers (quick), short
# training runs of the three stages on a tiny corpus with checkpoint / resume checks (quick).
bailando_add_test(NAME train_unit_test
  SOURCES reward_test.cc actor_critic_loss_test.cc
          ema_codebook_test.cc pose_standardizer_test.cc train_config_test.cc dance_data_test.cc window_sampler_test.cc
  LIBS bailando_train)
target_precompile_headers(train_unit_test PRIVATE <torch/torch.h>)

bailando_add_test(NAME train_stages_test
  SOURCES train_stages_test.cc tiny_corpus.cc
  LIBS bailando_train
  TIMEOUT 900)
target_precompile_headers(train_stages_test PRIVATE <torch/torch.h>)
