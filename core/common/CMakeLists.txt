# bailando_common: what every layer shares (no LibTorch, no gRPC): the constants and the SMPL
# skeleton, .npy I/O, file reading and atomic writing, the strict JSON object reader, ParallelFor,
# status macros and exit codes.
add_library(bailando_common
  exit_codes.cc
  file_io.cc
  json_reader.cc
  npy.cc
  npy_stream_writer.cc
  parallel_for.cc
  smpl_skeleton.cc
)
add_library(bailando::common ALIAS bailando_common)
bailando_target_defaults(bailando_common)
target_link_libraries(bailando_common
  PUBLIC absl::status absl::statusor absl::strings absl::span nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads)
