# Tests of the synthetic corpus (core/corpus/): all quick (a few seconds together).
bailando_add_test(NAME corpus_skeleton_test SOURCES skeleton_test.cc LIBS bailando_corpus LABELS quick)
bailando_add_test(NAME corpus_song_plan_test SOURCES song_plan_test.cc LIBS bailando_corpus LABELS quick)
bailando_add_test(NAME corpus_music_synth_test SOURCES music_synth_test.cc LIBS bailando_corpus LABELS quick)
bailando_add_test(NAME corpus_choreography_test SOURCES choreography_test.cc LIBS bailando_corpus LABELS quick)
bailando_add_test(NAME corpus_writer_test SOURCES corpus_writer_test.cc LIBS bailando_corpus PkgConfig::SNDFILE
                  LABELS quick)
bailando_add_test(NAME corpus_gif_writer_test SOURCES gif_writer_test.cc LIBS bailando_corpus LABELS quick)
bailando_add_test(NAME corpus_preview_test SOURCES preview_test.cc LIBS bailando_corpus LABELS quick)
# The features step needs the music front end.
if(TARGET bailando_audio)
  bailando_add_test(NAME corpus_features_test SOURCES corpus_features_test.cc LIBS bailando_corpus LABELS quick)
endif()
