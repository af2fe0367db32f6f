# client/: bailando_client (the C++ client library: streaming calls, live PCM input and its
# per-frame latency, health probe, the CLI as a function) and the bailando-client binary. Uses the
# proto, never service/; the audio library only to decode files for --live.
add_library(bailando_client
  client_cli.cc
  dance_client.cc
  live_latency.cc
  pcm_source.cc
)
add_library(bailando::client ALIAS bailando_client)
bailando_target_defaults(bailando_client)
target_link_libraries(bailando_client
  PUBLIC bailando_proto bailando_common bailando_motion gRPC::grpc++ absl::status absl::statusor absl::strings
         absl::str_format absl::time Threads::Threads
  PRIVATE bailando_audio CLI11::CLI11)

add_executable(bailando-client main.cc)
bailando_target_defaults(bailando-client)
target_link_libraries(bailando-client PRIVATE bailando_client)
install(TARGETS bailando-client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
