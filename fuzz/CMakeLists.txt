# libFuzzer targets (clang only): the music front end's `audio_features_fuzzer`, the containers'
# `npy_fuzzer` and `safetensors_fuzzer`, and their seed corpus generators; in the main tree also
# the Generate request stream's `request_stream_fuzzer` (it needs gRPC and the service; the gcc
# build runs the same file with its standalone driver: tests/service, request_stream_fuzz). Two
# ways in:
#  - standalone (what scripts/fuzz-audio.sh and scripts/fuzz-containers.sh do): cmake -S fuzz -B build-fuzz
#    -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang; builds only core/common + core/audio,
#    no LibTorch or gRPC, so it configures and compiles in about a minute;
#  - inside the main tree with -DBAILANDO_BUILD_FUZZERS=ON and clang as the compiler.
cmake_minimum_required(VERSION 3.25)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(bailando_fuzz LANGUAGES CXX C)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
  get_filename_component(BAILANDO_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
  list(APPEND CMAKE_MODULE_PATH ${BAILANDO_ROOT}/cmake)
  include(BailandoHelpers)
  find_package(Threads REQUIRED)
  find_package(absl CONFIG REQUIRED)
  find_package(nlohmann_json CONFIG REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
  pkg_check_modules(SAMPLERATE REQUIRED IMPORTED_TARGET samplerate)
  # Sanitizers on everything built here; coverage instrumentation only where it is useful.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(${BAILANDO_ROOT}/core/common ${CMAKE_BINARY_DIR}/core/common)
  add_subdirectory(${BAILANDO_ROOT}/core/audio ${CMAKE_BINARY_DIR}/core/audio)
  target_include_directories(bailando_common PUBLIC ${BAILANDO_ROOT})
  target_include_directories(bailando_audio PUBLIC ${BAILANDO_ROOT})
else()
  set(BAILANDO_ROOT ${PROJECT_SOURCE_DIR})
  if(NOT BAILANDO_SANITIZE)  # the main tree was not configured with sanitizers: add them here
    foreach(t bailando_audio bailando_common)
      target_compile_options(${t} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
    endforeach()
    set(BAILANDO_FUZZ_SANITIZE -fsanitize=address,undefined)
  endif()
endif()

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "libFuzzer targets need clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
endif()

# Edge coverage for the library, but no comparison tracing: the DSP's inner loops compare floats
# billions of times and trace-cmp makes one execution ~5x slower for no gain (the branches that
# matter are in the decoding and validation code, which keep their edge counters).
target_compile_options(bailando_audio PRIVATE -fsanitize=fuzzer-no-link -fno-sanitize-coverage=trace-cmp)
target_compile_options(bailando_common PRIVATE -fsanitize=fuzzer-no-link -fno-sanitize-coverage=trace-cmp)

add_executable(audio_features_fuzzer audio_features_fuzzer.cc)
target_include_directories(audio_features_fuzzer PRIVATE ${BAILANDO_ROOT})
target_compile_options(audio_features_fuzzer PRIVATE -fsanitize=fuzzer ${BAILANDO_FUZZ_SANITIZE})
target_link_options(audio_features_fuzzer PRIVATE -fsanitize=fuzzer ${BAILANDO_FUZZ_SANITIZE})
target_link_libraries(audio_features_fuzzer PRIVATE bailando_audio)

add_executable(audio_fuzz_seed_corpus make_seed_corpus.cc)
target_include_directories(audio_fuzz_seed_corpus PRIVATE ${BAILANDO_ROOT})
target_link_libraries(audio_fuzz_seed_corpus PRIVATE bailando_common PkgConfig::SNDFILE)

# The containers read from user files: .npy (core/common) and safetensors (core/model's reader,
# compiled in directly: it needs no LibTorch).
foreach(format npy safetensors)
  add_executable(${format}_fuzzer container_fuzzers.cc ${BAILANDO_ROOT}/core/model/safetensors.cc)
  target_include_directories(${format}_fuzzer PRIVATE ${BAILANDO_ROOT})
  target_compile_options(${format}_fuzzer PRIVATE -fsanitize=fuzzer ${BAILANDO_FUZZ_SANITIZE})
  target_link_options(${format}_fuzzer PRIVATE -fsanitize=fuzzer ${BAILANDO_FUZZ_SANITIZE})
  target_link_libraries(${format}_fuzzer PRIVATE bailando_common nlohmann_json::nlohmann_json)
endforeach()
target_compile_definitions(npy_fuzzer PRIVATE BAILANDO_FUZZ_NPY)

add_executable(container_seed_corpus container_seed_corpus.cc
               ${BAILANDO_ROOT}/core/model/safetensors.cc)
target_include_directories(container_seed_corpus PRIVATE ${BAILANDO_ROOT})
target_link_libraries(container_seed_corpus PRIVATE bailando_common nlohmann_json::nlohmann_json)

# The Generate RPC's request stream against an in-process server (request_stream_fuzzer.cc; seeds:
# `request_stream_fuzz --write-seeds DIR` from a normal build). Main tree only: the standalone
# project has no gRPC. The test double is compiled in (tests/ is added after fuzz/).
if(TARGET bailando_service)
  target_compile_options(bailando_service PRIVATE -fsanitize=fuzzer-no-link)
  if(NOT BAILANDO_SANITIZE)
    target_compile_options(bailando_service PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
  endif()
  add_executable(request_stream_fuzzer request_stream_fuzzer.cc
                 ${BAILANDO_ROOT}/tests/service/fake_dance_model.cc)
  target_include_directories(request_stream_fuzzer PRIVATE ${BAILANDO_ROOT})
  target_compile_options(request_stream_fuzzer PRIVATE -fsanitize=fuzzer ${BAILANDO_FUZZ_SANITIZE})
  target_link_options(request_stream_fuzzer PRIVATE -fsanitize=fuzzer ${BAILANDO_FUZZ_SANITIZE})
  target_link_libraries(request_stream_fuzzer PRIVATE bailando_service bailando_audio)
endif()
