# bench/service/: bailando-loadgen, the service's load generator (real gRPC, in-process server or
# a running one; --live streams PCM of the corpus synthesiser or a decoded file). Needs the real
# model facade.
add_executable(bailando-loadgen load_generator.cc)
bailando_target_defaults(bailando-loadgen)
target_link_libraries(bailando-loadgen PRIVATE bailando_service_facade bailando_client bailando_audio
                      bailando_corpus PkgConfig::HTTPLIB absl::flags absl::flags_parse
                      absl::flags_usage)

# bailando-soak: a long mixed load (normal, slow, cancelled, dropped, idle, bad and oversize
# streams) against an in-process server; checks outputs, the metrics' books and RSS growth.
add_executable(bailando-soak soak.cc)
bailando_target_defaults(bailando-soak)
target_link_libraries(bailando-soak PRIVATE bailando_service_facade bailando_client
                      absl::flags absl::flags_parse absl::flags_usage)
