# bailando_test_support: what every test binary links (bailando_add_test adds it): status
# matchers, temporary folders, access to the reference data in tests/data.
add_library(bailando_test_support temp_dir.cc test_data.cc)
bailando_target_defaults(bailando_test_support)
target_link_libraries(bailando_test_support PUBLIC
  bailando_common GTest::gtest GTest::gmock absl::strings)
target_compile_definitions(bailando_test_support PRIVATE
  BAILANDO_TEST_DATA_DIR="${BAILANDO_TEST_DATA_DIR}"
  BAILANDO_BINARY_DIR="${PROJECT_BINARY_DIR}")
