# tests/generation/: the facade (DanceModel, sessions, batching, the streaming decoder) on seeded
# random models and the converted reference model.
bailando_add_test(NAME generation_test SOURCES dance_model_test.cc sampling_test.cc
  LIBS bailando_generation bailando_model_testing)
