# The `bailando` tool. Each cmd_*.cc is one sub-command; the list is globbed so that adding a
# sub-command is adding a file.
file(GLOB BAILANDO_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_executable(bailando main.cc args.cc ${BAILANDO_COMMAND_SOURCES})
bailando_target_defaults(bailando)
target_link_libraries(bailando PRIVATE bailando_common absl::strings absl::status absl::statusor)
# Libraries the sub-commands need; each is linked when its part of core/ exists.
foreach(lib bailando_audio bailando_model bailando_corpus bailando_train)
  if(TARGET ${lib})
    target_link_libraries(bailando PRIVATE ${lib})
  endif()
endforeach()
