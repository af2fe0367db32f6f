# service/: the gRPC serving layer. bailando_service holds the reactors, batching scheduler,
# admission, metrics and server assembly and includes only the facade headers (no LibTorch, no
# DSP); bailando_service_facade binds the real model and audio front end; bailando-server is the
# binary.
find_package(Threads REQUIRED)
# Debian's cpp-httplib is a compiled library; its pkg-config flags (OpenSSL/zlib/brotli support)
# must match the header's view of its classes.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# The gateway's live WebSocket (/v1/live): websocketpp's header-only protocol core
# (libwebsocketpp-dev), without its Boost.Asio transport (service/live_socket.cc).
find_package(websocketpp CONFIG REQUIRED)
# The /metrics text exposition (service/metrics.cc): prometheus-cpp's core (prometheus-cpp-dev).
find_package(prometheus-cpp CONFIG REQUIRED)

add_library(bailando_service
  admission.cc
  auth.cc
  call_watchdog.cc
  dance_service.cc
  export_dance.cc
  memory_budget.cc
  gateway_connections.cc
  gateway_json.cc
  generate_reactor.cc
  http_gateway.cc
  live_socket.cc
  logging.cc
  metrics.cc
  metrics_http.cc
  scheduler.cc
  scheduler_config.cc
  server.cc
  server_config.cc
  service_context.cc
  service_metrics.cc
  session.cc
  status_util.cc
  stream_messages.cc
  stream_options.cc
  work_queue.cc
)
add_library(bailando::service ALIAS bailando_service)
bailando_target_defaults(bailando_service)
target_link_libraries(bailando_service
  PUBLIC bailando_proto bailando_common bailando_motion bailando_sampling bailando_precision gRPC::grpc++ gRPC::grpc++_reflection
         absl::status absl::statusor absl::strings absl::str_format absl::time absl::span
         Threads::Threads
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json OpenSSL::SSL OpenSSL::Crypto
          prometheus-cpp::core
          websocketpp::websocketpp)

add_library(bailando_server_flags server_flags.cc)
bailando_target_defaults(bailando_server_flags)
target_link_libraries(bailando_server_flags PUBLIC bailando_service absl::flags absl::flags_parse)

# The real model and music front end behind the service's backend interface.
add_library(bailando_service_facade facade_backend.cc)
add_library(bailando::service_facade ALIAS bailando_service_facade)
bailando_target_defaults(bailando_service_facade)
target_link_libraries(bailando_service_facade PUBLIC bailando_service bailando_generation bailando_audio)

add_executable(bailando-server main.cc)
bailando_target_defaults(bailando-server)
target_link_libraries(bailando-server PRIVATE bailando_service_facade bailando_server_flags
                      absl::flags absl::flags_parse absl::flags_usage)
install(TARGETS bailando-server RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
