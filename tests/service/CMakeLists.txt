# tests/service/: the serving layer. Unit tests run against a deterministic TEST DOUBLE of the
# facade (fake_dance_model.*); the gRPC tests also run the real tiny fixture model once
# core/model exists.
add_library(bailando_service_testing STATIC fake_dance_model.cc)
bailando_target_defaults(bailando_service_testing)
target_link_libraries(bailando_service_testing PUBLIC bailando_service)

bailando_add_test(NAME service_metrics_test SOURCES metrics_test.cc LIBS bailando_service)
bailando_add_test(NAME service_admission_test SOURCES admission_test.cc LIBS bailando_service)
bailando_add_test(NAME service_stream_options_test SOURCES stream_options_test.cc LIBS bailando_service)
bailando_add_test(NAME service_config_test SOURCES server_config_test.cc LIBS bailando_server_flags)
bailando_add_test(NAME service_scheduler_test SOURCES scheduler_test.cc LIBS bailando_service_testing
                  TIMEOUT 120)

# In-process gRPC tests. With core/model built they also run the real tiny fixture model
# (converted by tools/convert_bailando_checkpoint.py into a temporary directory).
add_library(bailando_service_grpc_testing STATIC grpc_test_support.cc)
bailando_target_defaults(bailando_service_grpc_testing)
target_link_libraries(bailando_service_grpc_testing
  PUBLIC bailando_service_testing bailando_client GTest::gtest
  PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(bailando_service_grpc_testing PRIVATE
  BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BAILANDO_FIXTURES_DIR="${BAILANDO_FIXTURES_DIR}"
  BAILANDO_PYTHON="${BAILANDO_PYTHON}")
if(TARGET bailando_service_facade)
  target_link_libraries(bailando_service_grpc_testing PUBLIC bailando_service_facade)
  target_compile_definitions(bailando_service_grpc_testing PUBLIC BAILANDO_HAVE_MODEL=1)
endif()
bailando_add_test(NAME service_grpc_test SOURCES service_grpc_test.cc LIBS bailando_service_grpc_testing
                  TIMEOUT 300)

# The binaries themselves (environment configuration, SIGTERM drain, exit codes).
if(TARGET bailando-server)
  bailando_add_test(NAME service_binary_test SOURCES server_binary_test.cc LIBS bailando_service_grpc_testing
                    TIMEOUT 300)
  add_dependencies(service_binary_test bailando-server bailando-client)
endif()
