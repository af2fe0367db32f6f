# tests/: GoogleTest suites, one folder per area of the tree; `ctest -L quick` runs the fast
# subset. Reference data lives in tests/data (README there); support/ is linked by every test.
find_package(GTest CONFIG REQUIRED)
# In a sanitizer build (-DBAILANDO_SANITIZE=..., scripts/sanitize.sh) these also carry the label
# `sanitize` (bailando_add_test): `ctest -L sanitize` there runs what that script builds.
set(BAILANDO_SANITIZE_TESTS service_grpc_test service_scheduler_test service_admission_test
    service_metrics_test service_stream_options_test service_config_test service_http_gateway_test client_cli_test
    service_model_repository_test request_stream_fuzz_smoke)
add_subdirectory(support)
add_subdirectory(common)
add_subdirectory(audio)
add_subdirectory(motion)
add_subdirectory(metrics)
add_subdirectory(model)
add_subdirectory(generation)
add_subdirectory(render)
add_subdirectory(corpus)
add_subdirectory(train)
add_subdirectory(service)
add_subdirectory(client)
add_subdirectory(tools)
add_subdirectory(web)
add_subdirectory(docs)
