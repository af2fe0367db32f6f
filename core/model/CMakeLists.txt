# bailando_model: the LibTorch model core (SepVQVAER, CrossCondGPT2 + critic, model directory
# I/O, the batched incremental GPT engine). service/ never links it directly: it goes through the
# facade in core/generation.
find_package(OpenMP REQUIRED)

# bailando_precision: the precision names and the CPU check (precision.h), plain C++, which the
# service needs to validate --precision without linking the model (as bailando_sampling).
add_library(bailando_precision precision.cc)
add_library(bailando::precision ALIAS bailando_precision)
bailando_target_defaults(bailando_precision)
target_link_libraries(bailando_precision PUBLIC absl::status absl::statusor PRIVATE absl::strings)

add_library(bailando_model
  model_config.cc
  safetensors.cc
  pose.cc
  vqvae.cc
  layers.cc
  gpt.cc
  model_io.cc
  skinny_gemm.cc
  low_precision_gemm.cc
  gpt_step_engine.cc
)
add_library(bailando::model ALIAS bailando_model)
bailando_target_defaults(bailando_model)
target_link_libraries(bailando_model PUBLIC
  bailando_common absl::status absl::statusor absl::strings absl::span nlohmann_json::nlohmann_json
  OpenMP::OpenMP_CXX)
target_link_libraries(bailando_model PUBLIC bailando_precision)
bailando_use_torch(bailando_model PUBLIC)
# These translation units do not use LibTorch; skipping its precompiled header keeps them quick.
set_source_files_properties(model_config.cc safetensors.cc pose.cc precision.cc skinny_gemm.cc
  low_precision_gemm.cc
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
# The packed kernels' results must not depend on which register block computes an output: no
# compiler-formed fused multiply-adds there (the explicit ones are the same everywhere).
set_source_files_properties(low_precision_gemm.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
