# bench/service/: bailando-loadgen, the service's load generator (real gRPC, in-process server or
# a running one; --live streams PCM of the corpus synthesiser or a decoded file). Needs the real
# model facade.
add_executable(bailando-loadgen load_generator.cc)
bailando_target_defaults(bailando-loadgen)
target_link_libraries(bailando-loadgen PRIVATE bailando_service_facade bailando_scheduler_flags
                      bailando_client bailando_audio bailando_corpus PkgConfig::HTTPLIB absl::flags absl::flags_parse
                      absl::flags_usage)

# bailando-soak: a long mixed load (normal, slow, cancelled, dropped, idle, bad and oversize
# streams) against an in-process server; checks outputs, the metrics' books and RSS growth.
add_executable(bailando-soak soak.cc)
bailando_target_defaults(bailando-soak)
target_link_libraries(bailando-soak PRIVATE bailando_service_facade bailando_client
                      absl::flags absl::flags_parse absl::flags_usage)

# The live mode's smoke test on the shipped demo model: 3 s of synthesised PCM per stream at twice
# real time, one and two streams; fails when a stream fails, a frame arrives ahead of its music
# (exit 1) or the two-stream row reports no frames.
if(BAILANDO_BUILD_TESTS)
  add_test(NAME loadgen_live_smoke
           COMMAND bash -c "set -o pipefail; '$<TARGET_FILE:bailando-loadgen>' --model_dir models/demo --live --low_latency --live_seconds 3 --live_pace 2 --concurrency 1,2 --min_codes_per_chunk 1 | tee /dev/stderr | grep -E '^2 +[|] +[1-9][0-9]* +[|]' > /dev/null"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(loadgen_live_smoke PROPERTIES LABELS "slow" TIMEOUT 300)
endif()
