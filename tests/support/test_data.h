// The reference data in tests/data (tests/data/README.md): paths and loading that fail the
// calling test, naming the path, when a file is missing or malformed.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "core/common/npy.h"
#include "nlohmann/json.hpp"

namespace bailando::testing {

// BAILANDO_TEST_DATA_DIR + "/" + relative (the CMake default is the repository's tests/data).
std::string TestDataPath(const std::string& relative);

// ReadNpy / ReadJsonFile of TestDataPath(relative); the status names the full path. Use with
// ASSERT_OK_AND_ASSIGN so that a missing file stops the test.
absl::StatusOr<NpyArray> ReadTestNpy(const std::string& relative);
absl::StatusOr<nlohmann::json> ReadTestJson(const std::string& relative);
// The whole file's bytes.
absl::StatusOr<std::string> ReadTestFile(const std::string& relative);

}  // namespace bailando::testing
