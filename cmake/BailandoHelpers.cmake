# Shared CMake helpers: warnings, LibTorch usage, tests.

set(BAILANDO_WARNINGS -Wall -Wextra -Wno-unused-parameter)

# bailando_target_defaults(target): project warnings and include root.
function(bailando_target_defaults target)
  target_compile_options(${target} PRIVATE ${BAILANDO_WARNINGS})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

# bailando_use_torch(target [PUBLIC|PRIVATE]): link LibTorch and precompile its umbrella header,
# which cuts the compile time of every LibTorch translation unit several-fold.
function(bailando_use_torch target)
  set(scope PRIVATE)
  if(ARGC GREATER 1)
    set(scope ${ARGV1})
  endif()
  target_link_libraries(${target} ${scope} ${TORCH_LIBRARIES})
  target_include_directories(${target} SYSTEM ${scope} ${TORCH_INCLUDE_DIRS})
  target_precompile_headers(${target} PRIVATE <torch/torch.h>)
endfunction()

# bailando_add_test(NAME n SOURCES a.cc ... [LIBS l ...] [LABELS quick|slow ...] [TIMEOUT s])
# One GoogleTest binary with the test support library (tests/support), run from the project root
# so that relative paths read naturally.
function(bailando_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  bailando_target_defaults(${T_NAME})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} bailando_test_support
                        GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE
    BAILANDO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BAILANDO_BINARY_DIR="${PROJECT_BINARY_DIR}"
    BAILANDO_PYTHON="${BAILANDO_PYTHON}")
  set_target_properties(${T_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${T_NAME} COMMAND ${T_NAME} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  if(NOT T_LABELS)
    set(T_LABELS quick)
  endif()
  if(BAILANDO_SANITIZE AND T_NAME IN_LIST BAILANDO_SANITIZE_TESTS)
    list(APPEND T_LABELS sanitize)
  endif()
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT})
endfunction()
