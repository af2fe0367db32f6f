# tests/client/: the client library and CLI (against an in-process server with the facade TEST
# DOUBLE from tests/service/, a recording DanceService for the live sender, and the real server on
# the tiny reference model for --live).
bailando_add_test(NAME client_cli_test SOURCES client_cli_test.cc live_client_test.cc
                  LIBS bailando_service_grpc_testing TIMEOUT 180)
