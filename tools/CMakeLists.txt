# tools/: the `bailando` command-line tool (offline generation, features, training, corpus).
add_subdirectory(bailando)
