# bailando_generation: the facade service/ and tools/ use (DanceModel, GenerationSession,
# StreamingDecoder). Its header dance_model.h has no LibTorch (only the plain precision.h); the
# implementation binds the model.
# bailando_sampling: the code choice rules (validation, seeded draws), plain C++, which the
# service also needs to validate a stream's options without linking the model.
add_library(bailando_sampling sampling.cc)
add_library(bailando::sampling ALIAS bailando_sampling)
bailando_target_defaults(bailando_sampling)
target_link_libraries(bailando_sampling PUBLIC absl::status absl::span PRIVATE absl::strings)

add_library(bailando_generation
  dance_model.cc
  streaming_decoder.cc
)
add_library(bailando::generation ALIAS bailando_generation)
bailando_target_defaults(bailando_generation)
target_link_libraries(bailando_generation
  PUBLIC bailando_common bailando_motion bailando_sampling bailando_precision absl::status
         absl::statusor absl::span
  PRIVATE bailando_model absl::strings)
bailando_use_torch(bailando_generation PRIVATE)
# The streaming decoder does not use LibTorch; skipping its precompiled header keeps it quick.
set_source_files_properties(streaming_decoder.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
