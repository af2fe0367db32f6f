# tests/service/: the serving layer. Unit tests run against a deterministic TEST DOUBLE of the
# facade (fake_dance_model.*); the gRPC tests also run the real reference model
# (tests/data/bailando-tiny, converted by tools/convert_bailando_checkpoint.py into a temporary
# folder).
add_library(bailando_service_testing STATIC fake_dance_model.cc)
bailando_target_defaults(bailando_service_testing)
target_link_libraries(bailando_service_testing PUBLIC bailando_service)

bailando_add_test(NAME service_metrics_test SOURCES metrics_test.cc LIBS bailando_service)
bailando_add_test(NAME service_admission_test SOURCES admission_test.cc LIBS bailando_service)
bailando_add_test(NAME service_stream_options_test SOURCES stream_options_test.cc LIBS bailando_service)
bailando_add_test(NAME service_config_test SOURCES server_config_test.cc LIBS bailando_server_flags)
# It reads deploy/k8s (the memory budget must fit the pod's limit).
target_compile_definitions(service_config_test PRIVATE BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
bailando_add_test(NAME service_scheduler_test SOURCES scheduler_test.cc LIBS bailando_service_testing
                  TIMEOUT 120)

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

# The binaries themselves (environment configuration, SIGTERM drain, exit codes).
bailando_add_test(NAME service_binary_test SOURCES server_binary_test.cc
                  LIBS bailando_service_grpc_testing TIMEOUT 300)
add_dependencies(service_binary_test bailando-server bailando-client)
