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
target_sources(bailando_audio_test_util PRIVATE audio_file_util.cc)
target_link_libraries(bailando_audio_test_util PUBLIC PkgConfig::SNDFILE absl::status absl::strings)
bailando_add_test(NAME audio_front_end_test SOURCES audio_front_end_test.cc
  LIBS bailando_audio bailando_audio_test_util PkgConfig::SNDFILE LABELS quick)
bailando_add_test(NAME audio_bad_input_test SOURCES bad_input_test.cc
  LIBS bailando_audio bailando_audio_test_util PkgConfig::SNDFILE LABELS quick)

# A short libFuzzer run of the front end (fuzz/, scripts/fuzz-audio.sh): a clang + ASan/UBSan build
# of core/common + core/audio only, in this build tree, then 20 s of fuzzing from the generated
# seed corpus. About 1.5 minutes of CI on 2 cores, most of it the clang build.
find_program(BAILANDO_CLANGXX clang++)
if(BAILANDO_CLANGXX)
  add_test(NAME audio_fuzz_smoke COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz-audio.sh 20
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(audio_fuzz_smoke PROPERTIES
    ENVIRONMENT "FUZZ_BUILD_DIR=${PROJECT_BINARY_DIR}/fuzz-clang;FUZZ_FRESH_CORPUS=1" LABELS "slow;fuzz" TIMEOUT 900)
endif()
