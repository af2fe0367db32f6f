# tests/: GoogleTest suites, one folder per area of the tree; `ctest -L quick` runs the fast
# subset. Reference data lives in tests/data (README there); support/ is linked by every test.
find_package(GTest CONFIG REQUIRED)
add_subdirectory(support)
add_subdirectory(common)
add_subdirectory(audio)
add_subdirectory(model)
add_subdirectory(generation)
add_subdirectory(render)
add_subdirectory(corpus)
add_subdirectory(train)
add_subdirectory(service)
add_subdirectory(client)
add_subdirectory(tools)
