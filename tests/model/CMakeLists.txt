# tests/model/: the model core. Parity converts the reference checkpoints in
# tests/data/bailando-tiny with the project's converter (BAILANDO_PYTHON) inside the run; the
# others use seeded random models. bailando_model_testing gives those model folders to the
# generation and tools tests too.
add_library(bailando_model_testing STATIC test_models.cc)
bailando_target_defaults(bailando_model_testing)
target_link_libraries(bailando_model_testing PUBLIC bailando_test_support absl::strings)
target_compile_definitions(bailando_model_testing PRIVATE
  BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BAILANDO_BINARY_DIR="${PROJECT_BINARY_DIR}"
  BAILANDO_PYTHON="${BAILANDO_PYTHON}")
add_dependencies(bailando_model_testing bailando)

bailando_add_test(NAME model_format_test SOURCES model_format_test.cc LIBS bailando_model)

bailando_add_test(NAME model_parity_test SOURCES model_parity_test.cc
  LIBS bailando_generation bailando_model bailando_model_testing)
bailando_use_torch(model_parity_test)

bailando_add_test(NAME low_precision_gemm_test SOURCES low_precision_gemm_test.cc LIBS bailando_model)

bailando_add_test(NAME gpt_step_engine_test SOURCES gpt_step_engine_test.cc LIBS bailando_model)
bailando_use_torch(gpt_step_engine_test)
# The same suite on the AVX2 path (recomputed windows through the row-stable OpenBLAS layout),
# which machines without AVX-512 take.
add_test(NAME gpt_step_engine_avx2_test COMMAND gpt_step_engine_test
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(gpt_step_engine_avx2_test PROPERTIES LABELS quick TIMEOUT 600
                     ENVIRONMENT BAILANDO_SKINNY_ISA=avx2)

bailando_add_test(NAME model_files_test SOURCES model_files_test.cc
  LIBS bailando_generation bailando_model bailando_model_testing)
bailando_use_torch(model_files_test)
