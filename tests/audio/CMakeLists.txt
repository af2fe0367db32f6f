# Music front end tests: DSP building blocks, the fixture agreement of every intermediate (both
# profiles), decoding + resampling against the reference signals, and bad input.
add_library(bailando_audio_test_util STATIC fixture_util.cc)
bailando_target_defaults(bailando_audio_test_util)
target_link_libraries(bailando_audio_test_util PUBLIC bailando_common GTest::gtest)
target_compile_definitions(bailando_audio_test_util PRIVATE BAILANDO_FIXTURES_DIR="${BAILANDO_FIXTURES_DIR}")

bailando_add_test(NAME audio_feature_pipeline_test SOURCES feature_pipeline_test.cc
  LIBS bailando_audio bailando_audio_test_util nlohmann_json::nlohmann_json LABELS quick)
bailando_add_test(NAME audio_dsp_test
  SOURCES fft_test.cc median_filter_test.cc resampy_halfband_test.cc stft_test.cc
  LIBS bailando_audio LABELS quick)
