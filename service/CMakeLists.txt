# service/: the gRPC serving layer. bailando_service holds the reactors, batching scheduler,
# admission, metrics and server assembly and includes only the facade headers (no LibTorch, no
# DSP); bailando_service_facade binds the real model and audio front end; bailando-server is the
# binary.
find_package(Threads REQUIRED)
# Debian's cpp-httplib is a compiled library; its pkg-config flags (OpenSSL/zlib/brotli support)
# must match the header's view of its classes.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# The gateway's live WebSocket (/v1/live): websocketpp's header-only protocol core
# (libwebsocketpp-dev), without its Boost.Asio transport (service/http/live_socket.cc).
find_package(websocketpp CONFIG REQUIRED)
# The /metrics text exposition (service/observability/metrics.cc): prometheus-cpp's core
# (prometheus-cpp-dev).
find_package(prometheus-cpp CONFIG REQUIRED)

add_library(bailando_service
  # the server's assembly and the state its parts share
  server.cc
  service_context.cc
  # rpc/: the gRPC calls: DanceService, the Generate reactor, auth, time limits, request options
  # and validation, the messages sent, absl -> gRPC statuses
  rpc/auth.cc
  rpc/call_watchdog.cc
  rpc/dance_service.cc
  rpc/export_dance.cc
  rpc/generate_reactor.cc
  rpc/status_util.cc
  rpc/stream_messages.cc
  rpc/stream_options.cc
  # models/: the model repository on disk and the served versions (states, the pick, unloading)
  models/model_registry.cc
  models/model_repository.cc
  # scheduling/: admission, the input budget, the batching worker pool and the streams' sessions
  scheduling/admission.cc
  scheduling/memory_budget.cc
  scheduling/scheduler.cc
  scheduling/scheduler_config.cc
  scheduling/session.cc
  scheduling/work_queue.cc
  # http/: the HTTP/JSON gateway, its connections and live WebSocket, the /metrics endpoint, the
  # probes both serve
  http/gateway_connections.cc
  http/gateway_json.cc
  http/health_probes.cc
  http/http_gateway.cc
  http/live_socket.cc
  http/metrics_http.cc
  # config/: the effective configuration (its flags are bailando_server_flags, below)
  config/server_config.cc
  # observability/: Prometheus metrics and the log
  observability/logging.cc
  observability/metrics.cc
  observability/service_metrics.cc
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

# The scheduler's flags, shared by bailando-server and bailando-loadgen (defined once).
add_library(bailando_scheduler_flags config/scheduler_flags.cc)
bailando_target_defaults(bailando_scheduler_flags)
target_link_libraries(bailando_scheduler_flags PUBLIC bailando_service absl::flags)

add_library(bailando_server_flags config/server_flags.cc)
bailando_target_defaults(bailando_server_flags)
target_link_libraries(bailando_server_flags PUBLIC bailando_service bailando_scheduler_flags
                      absl::flags absl::flags_parse)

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
