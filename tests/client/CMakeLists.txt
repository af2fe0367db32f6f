# tests/client/: the client library and CLI (against an in-process server with the facade TEST
# DOUBLE from tests/service/).
bailando_add_test(NAME client_cli_test SOURCES client_cli_test.cc LIBS bailando_service_grpc_testing
                  TIMEOUT 120)
