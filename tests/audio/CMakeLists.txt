# tests/audio/: the music front end. DSP building blocks; every intermediate against the
# reference data of both profiles (tests/data/features*); decoding and the essentia-equivalent
# resampler bit for bit; codecs and bad input; a short libFuzzer run.
add_library(bailando_audio_testing STATIC reference_data.cc audio_file_util.cc)
bailando_target_defaults(bailando_audio_testing)
target_link_libraries(bailando_audio_testing
  PUBLIC bailando_audio bailando_test_support GTest::gtest
  PRIVATE PkgConfig::SNDFILE OpenSSL::Crypto absl::strings absl::str_format)

bailando_add_test(NAME audio_feature_pipeline_test SOURCES feature_pipeline_test.cc
  LIBS bailando_audio_testing)
bailando_add_test(NAME audio_dsp_test
  SOURCES fft_test.cc median_filter_test.cc resampy_halfband_test.cc stft_test.cc
  LIBS bailando_audio)
bailando_add_test(NAME audio_front_end_test SOURCES audio_front_end_test.cc bad_input_test.cc
  LIBS bailando_audio_testing PkgConfig::SNDFILE)

# A short libFuzzer run of the front end (fuzz/, scripts/fuzz-audio.sh): a clang + ASan/UBSan build
# of core/common + core/audio only, in this build tree, then 20 s of fuzzing from the generated
# seed corpus. About 1.5 minutes of CI on 2 cores, most of it the clang build.
add_test(NAME audio_fuzz_smoke COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz-audio.sh 20
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(audio_fuzz_smoke PROPERTIES
  ENVIRONMENT "FUZZ_BUILD_DIR=${PROJECT_BINARY_DIR}/fuzz-clang;FUZZ_FRESH_CORPUS=1"
  LABELS "slow;fuzz" TIMEOUT 900 RESOURCE_LOCK fuzz-clang)

bailando_add_test(NAME audio_live_features_test SOURCES live_features_test.cc
  LIBS bailando_audio_testing LABELS quick)
