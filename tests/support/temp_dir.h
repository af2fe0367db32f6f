// Temporary folders for tests: a fresh folder under the build tree, removed when the object goes
// away (kept when BAILANDO_KEEP_TEST_FILES is set, to look at what a test wrote).
#pragma once

#include <string>

namespace bailando::testing {

class TempDir {
 public:
  // BAILANDO_BINARY_DIR/test-tmp/<name>-<pid>-<n>; fails the test if it cannot be created.
  explicit TempDir(const std::string& name = "tmp");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  // path() + "/" + relative.
  std::string File(const std::string& relative) const;

 private:
  std::string path_;
};

// A fresh folder that lives until the test program ends (for models and data that several tests
// share); the same name again gives a new, empty folder.
std::string ProcessTempDir(const std::string& name);

// Runs a shell command; returns its exit status (-1 if it did not run or was killed).
int RunCommand(const std::string& command);

// Whether a file or folder exists.
bool PathExists(const std::string& path);

}  // namespace bailando::testing
