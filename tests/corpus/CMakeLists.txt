# tests/corpus/: the synthetic corpus (skeleton body, song plans, synthesiser, choreography,
# writer, the features step). A few seconds together.
bailando_add_test(NAME corpus_test
  SOURCES skeleton_test.cc song_plan_test.cc music_synth_test.cc choreography_test.cc
          corpus_writer_test.cc corpus_features_test.cc
  LIBS bailando_corpus bailando_metrics PkgConfig::SNDFILE)
