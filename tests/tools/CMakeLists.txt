# tests/tools/: the `bailando` command line as a script drives it (exit codes, messages, outputs),
# and the README's demo command end to end on the shipped model (slow).
bailando_add_test(NAME tools_cli_test SOURCES cli_test.cc LIBS bailando_model_testing)
add_dependencies(tools_cli_test bailando)

bailando_add_test(NAME demo_test SOURCES demo_test.cc LIBS bailando_common LABELS slow TIMEOUT 1800)
add_dependencies(demo_test bailando bailando-server bailando-client)

bailando_add_test(NAME tools_features_cli_test SOURCES features_cli_test.cc
  LIBS bailando_model_testing bailando_audio LABELS quick)
add_dependencies(tools_features_cli_test bailando)
