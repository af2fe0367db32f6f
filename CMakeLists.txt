# Bailando serving stack: music-driven 3D dance generation (CVPR 2022) in C++/LibTorch, served over gRPC.
cmake_minimum_required(VERSION 3.25)
project(bailando VERSION 0.2.0 LANGUAGES CXX C)

option(BAILANDO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(BAILANDO_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(BAILANDO_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(BAILANDO_BUILD_WEB "Copy the web viewer and its three.js (node_modules) into the build" ON)
set(BAILANDO_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Reference data made with the original implementations (tests/data/README.md).
set(BAILANDO_TEST_DATA_DIR "${CMAKE_SOURCE_DIR}/tests/data" CACHE PATH "Reference data of the tests")
# Debian's python3-torch lives under the system interpreter, not the python3 on PATH.
set(BAILANDO_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python with torch + numpy for tooling")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(BailandoHelpers)
include(GNUInstallDirs)

find_package(Threads REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Torch REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(SAMPLERATE REQUIRED IMPORTED_TARGET samplerate)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)

if(BAILANDO_SANITIZE)
  add_compile_options(-fsanitize=${BAILANDO_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${BAILANDO_SANITIZE})
endif()

# Layers point downwards only: core (no gRPC) -> service -> client; tools use core.
add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(service)
add_subdirectory(client)
add_subdirectory(tools)
if(BAILANDO_BUILD_WEB)
  add_subdirectory(web)  # the browser viewer the server's HTTP port serves (needs npm ci)
endif()
if(BAILANDO_BUILD_FUZZERS)
  add_subdirectory(fuzz)  # clang only; scripts/fuzz-audio.sh builds the same targets standalone
endif()

if(BAILANDO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BAILANDO_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# `cmake --install build --prefix P`: the binaries in P/bin (component `runtime`), the demo model
# and the model configs in P/share/bailando (`model`), the docs in P/share/doc/bailando (`docs`).
# The container image installs `runtime` and `docs` (docker/Dockerfile).
install(DIRECTORY models/demo DESTINATION ${CMAKE_INSTALL_DATADIR}/bailando/models COMPONENT model)
install(DIRECTORY configs DESTINATION ${CMAKE_INSTALL_DATADIR}/bailando COMPONENT model)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT docs)
install(FILES README.md LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT docs)
