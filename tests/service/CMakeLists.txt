# tests/service/: the serving layer. Unit tests run against a deterministic TEST DOUBLE of the
# facade (fake_dance_model.*); the gRPC tests also run the real reference model
# (tests/data/bailando-tiny, converted by tools/convert_bailando_checkpoint.py into a temporary
# folder).
add_library(bailando_service_testing STATIC fake_dance_model.cc)
bailando_target_defaults(bailando_service_testing)
# The real live (PCM) front end behind the fake model (fake_dance_model.h, FakeBackend).
target_link_libraries(bailando_service_testing PUBLIC bailando_service bailando_audio)

bailando_add_test(NAME service_metrics_test SOURCES metrics_test.cc LIBS bailando_service)
bailando_add_test(NAME service_admission_test SOURCES admission_test.cc LIBS bailando_service)
# PcmFormat goes through the live front end's own check (ValidatePcmFormat, bailando_audio).
bailando_add_test(NAME service_stream_options_test SOURCES stream_options_test.cc
                  LIBS bailando_service bailando_audio)
bailando_add_test(NAME service_memory_budget_test SOURCES memory_budget_test.cc LIBS bailando_service)
bailando_add_test(NAME service_config_test SOURCES server_config_test.cc LIBS bailando_server_flags)
# It reads deploy/k8s (the memory budget must fit the pod's limit).
target_compile_definitions(service_config_test PRIVATE BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
bailando_add_test(NAME service_scheduler_test SOURCES scheduler_test.cc LIBS bailando_service_testing
                  TIMEOUT 120)
bailando_add_test(NAME service_live_session_test SOURCES live_session_test.cc
                  LIBS bailando_service_testing)

# In-process gRPC tests, on the test double and on the real model.
add_library(bailando_service_grpc_testing STATIC grpc_test_support.cc)
bailando_target_defaults(bailando_service_grpc_testing)
target_link_libraries(bailando_service_grpc_testing
  PUBLIC bailando_service_testing bailando_service_facade bailando_client bailando_test_support
         bailando_model_testing GTest::gtest
  PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(bailando_service_grpc_testing PRIVATE
  BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BAILANDO_PYTHON="${BAILANDO_PYTHON}")
bailando_add_test(NAME service_grpc_test SOURCES service_grpc_test.cc LIBS bailando_service_grpc_testing
                  TIMEOUT 300)
# Live (PCM) input end to end: format checks, chunking, the tiny model's codes against the offline
# run of the live front end, the limits, cancellation, the live metrics.
bailando_add_test(NAME service_live_test SOURCES service_live_test.cc
                  LIBS bailando_service_grpc_testing bailando_audio TIMEOUT 300)

# Probes (liveness, readiness while loading and draining) and the per-token stream limit.
bailando_add_test(NAME service_operations_test SOURCES service_operations_test.cc
                  LIBS bailando_service_grpc_testing TIMEOUT 120)

# The model repository: its folder scan, hot reload with streams in flight, failed versions,
# several models, the model statuses and per-model health (on the test double).
bailando_add_test(NAME service_model_repository_test SOURCES model_repository_test.cc
                  LIBS bailando_service_grpc_testing TIMEOUT 120)

# The HTTP/JSON gateway over plain HTTP (the same service behind it).
bailando_add_test(NAME service_http_gateway_test SOURCES http_gateway_test.cc
                  LIBS bailando_service_grpc_testing PkgConfig::HTTPLIB TIMEOUT 300)

# The binaries themselves (environment configuration, SIGTERM drain, exit codes).
bailando_add_test(NAME service_binary_test SOURCES server_binary_test.cc
                  LIBS bailando_service_grpc_testing TIMEOUT 300)
add_dependencies(service_binary_test bailando-server bailando-client)

# The Generate request stream fuzz target (fuzz/request_stream_fuzzer.cc) with its standalone
# driver, for any compiler: the deterministic seed corpus, then mutated seeds and random inputs
# for 20 s against an in-process server (the test double behind the real audio front end); it
# aborts on a violated invariant. With clang and -DBAILANDO_BUILD_FUZZERS=ON, fuzz/CMakeLists.txt
# builds the same file as the libFuzzer target request_stream_fuzzer.
add_executable(request_stream_fuzz ${PROJECT_SOURCE_DIR}/fuzz/request_stream_fuzzer.cc)
bailando_target_defaults(request_stream_fuzz)
target_compile_definitions(request_stream_fuzz PRIVATE BAILANDO_FUZZ_STANDALONE_MAIN)
target_link_libraries(request_stream_fuzz PRIVATE bailando_service_testing bailando_audio)
set_target_properties(request_stream_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
add_test(NAME request_stream_fuzz_smoke COMMAND request_stream_fuzz --seconds 20)
set_tests_properties(request_stream_fuzz_smoke PROPERTIES LABELS "fuzz" TIMEOUT 300)
if(BAILANDO_SANITIZE AND request_stream_fuzz_smoke IN_LIST BAILANDO_SANITIZE_TESTS)
  set_property(TEST request_stream_fuzz_smoke APPEND PROPERTY LABELS sanitize)
endif()
