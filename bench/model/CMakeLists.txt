# bench/model: model core benchmarks (full-size random model; see model_bench.cc).
add_executable(model_bench model_bench.cc)
bailando_target_defaults(model_bench)
target_link_libraries(model_bench PRIVATE bailando_generation bailando_model benchmark::benchmark)
target_compile_definitions(model_bench PRIVATE
  BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BAILANDO_BINARY_DIR="${PROJECT_BINARY_DIR}")
bailando_use_torch(model_bench)

# Fidelity of the bf16 / int8 engines against fp32 (teacher-forced top-1 agreement, logit error).
add_executable(precision_fidelity precision_fidelity.cc)
bailando_target_defaults(precision_fidelity)
target_link_libraries(precision_fidelity PRIVATE bailando_model bailando_corpus CLI11::CLI11
  absl::strings)
bailando_use_torch(precision_fidelity)
