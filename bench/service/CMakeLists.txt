# bench/service/: bailando-loadgen, the service's load generator (real gRPC, in-process server or
# a running one). Needs the real model facade.
add_executable(bailando-loadgen load_generator.cc)
bailando_target_defaults(bailando-loadgen)
target_link_libraries(bailando-loadgen PRIVATE bailando_service_facade bailando_client PkgConfig::HTTPLIB
                      absl::flags absl::flags_parse absl::flags_usage)
