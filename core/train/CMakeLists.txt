# bailando_train: training of the three Bailando stages on CPU (VQ-VAE choreographic memory, GPT,
# actor-critic fine-tuning), their data readers, rewards and metrics, checkpoints and evaluation.
add_library(bailando_train
  dance_clip.cc
  corpus_reader.cc
  bailando_reader.cc
  dataset.cc
  train_config.cc
  progress.cc
  adam.cc
  window_sampler.cc
  checkpoint.cc
  training_model.cc
  ema_codebook.cc
  pose_standardizer.cc
  vqvae_trainer.cc
  clip_codes.cc
  gpt_trainer.cc
  reward.cc
  actor_critic_loss.cc
  greedy_sampler.cc
  actor_critic_trainer.cc
  evaluator.cc
  model_export.cc
)
add_library(bailando::train ALIAS bailando_train)
bailando_target_defaults(bailando_train)
target_link_libraries(bailando_train PUBLIC
  bailando_model bailando_generation bailando_corpus bailando_audio bailando_metrics bailando_common
  absl::status absl::statusor absl::strings absl::str_format absl::span
  nlohmann_json::nlohmann_json)
bailando_use_torch(bailando_train PUBLIC)
# LibTorch-free translation units skip the precompiled header.
set_source_files_properties(dance_clip.cc corpus_reader.cc bailando_reader.cc dataset.cc train_config.cc
  progress.cc window_sampler.cc
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
