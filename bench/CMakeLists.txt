# bench/: Google Benchmark binaries and load generators (not part of the test run).
find_package(benchmark CONFIG REQUIRED)
add_subdirectory(audio)
add_subdirectory(cleanup)
add_subdirectory(model)
add_subdirectory(motion)
add_subdirectory(service)
