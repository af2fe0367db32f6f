# tests/common/: the shared layer (npy, file I/O, the JSON reader, ParallelFor, the skeleton).
bailando_add_test(NAME common_test
  SOURCES npy_test.cc npy_stream_writer_test.cc file_io_test.cc json_reader_test.cc parallel_for_test.cc
          smpl_skeleton_test.cc exit_codes_test.cc
  LIBS bailando_common)

# A short libFuzzer run of the .npy and safetensors readers (fuzz/, scripts/fuzz-containers.sh):
# the clang + ASan/UBSan build shared with audio_fuzz_smoke (hence the lock), then 15 s per reader
# from the generated seeds.
add_test(NAME container_fuzz_smoke COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz-containers.sh 15
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(container_fuzz_smoke PROPERTIES
  ENVIRONMENT "FUZZ_BUILD_DIR=${PROJECT_BINARY_DIR}/fuzz-clang;FUZZ_FRESH_CORPUS=1"
  LABELS "slow;fuzz" TIMEOUT 900 RESOURCE_LOCK fuzz-clang)
