// Reference data access for tests (see test_data.h).
#include "tests/support/test_data.h"

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/json_reader.h"

namespace bailando::testing {

std::string TestDataPath(const std::string& relative) {
  return absl::StrCat(BAILANDO_TEST_DATA_DIR, "/", relative);
}

absl::StatusOr<NpyArray> ReadTestNpy(const std::string& relative) {
  return ReadNpy(TestDataPath(relative));
}

absl::StatusOr<nlohmann::json> ReadTestJson(const std::string& relative) {
  return ReadJsonFile(TestDataPath(relative));
}

absl::StatusOr<std::string> ReadTestFile(const std::string& relative) {
  return ReadFile(TestDataPath(relative));
}

}  // namespace bailando::testing
