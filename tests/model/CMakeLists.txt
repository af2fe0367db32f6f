# Model core tests. Fixture parity converts ../shared/fixtures/bailando-tiny with the project's
# converter (BAILANDO_PYTHON) inside the run; the others use seeded random models.
bailando_add_test(NAME model_format_test SOURCES model_format_test.cc LIBS bailando_model LABELS quick)

bailando_add_test(NAME model_parity_test SOURCES model_parity_test.cc test_models.cc LIBS bailando_model LABELS quick)
bailando_use_torch(model_parity_test)

bailando_add_test(NAME gpt_step_engine_test SOURCES gpt_step_engine_test.cc LIBS bailando_model LABELS quick)
bailando_use_torch(gpt_step_engine_test)
# The same suite on the AVX2 path (recomputed windows through the row-stable OpenBLAS layout),
# which machines without AVX-512 take.
add_test(NAME gpt_step_engine_avx2_test COMMAND gpt_step_engine_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(gpt_step_engine_avx2_test PROPERTIES LABELS quick TIMEOUT 600 ENVIRONMENT BAILANDO_SKINNY_ISA=avx2)

bailando_add_test(NAME model_files_test SOURCES model_files_test.cc test_models.cc LIBS bailando_model LABELS quick)
bailando_use_torch(model_files_test)

# These two drive the `bailando` binary (init-model, generate) as a script would.
bailando_add_test(NAME dance_model_test SOURCES dance_model_test.cc test_models.cc LIBS bailando_model LABELS quick)
bailando_add_test(NAME model_cli_test SOURCES cli_test.cc test_models.cc LIBS bailando_model LABELS quick)
add_dependencies(dance_model_test bailando)
add_dependencies(model_cli_test bailando)
