# The `bailando` tool. Each cmd_*.cc is one sub-command; the list is globbed so that adding a
# sub-command is adding a file.
file(GLOB BAILANDO_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_executable(bailando main.cc options.cc ${BAILANDO_COMMAND_SOURCES})
bailando_target_defaults(bailando)
target_link_libraries(bailando PRIVATE
  bailando_common bailando_audio bailando_generation bailando_model bailando_render
  bailando_corpus bailando_train bailando_motion bailando_metrics CLI11::CLI11 absl::strings absl::str_format absl::status
  absl::statusor)
install(TARGETS bailando RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
