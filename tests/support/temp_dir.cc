// Temporary test folders (see temp_dir.h).
#include "tests/support/temp_dir.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace bailando::testing {

TempDir::TempDir(const std::string& name) {
  static std::atomic<int> counter{0};
  path_ = absl::StrCat(BAILANDO_BINARY_DIR, "/test-tmp/", name, "-", getpid(), "-",
                       counter.fetch_add(1));
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
  std::filesystem::create_directories(path_, ec);
  EXPECT_FALSE(ec) << "cannot create " << path_ << ": " << ec.message();
}

TempDir::~TempDir() {
  if (std::getenv("BAILANDO_KEEP_TEST_FILES") != nullptr) return;
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::File(const std::string& relative) const {
  return absl::StrCat(path_, "/", relative);
}

std::string ProcessTempDir(const std::string& name) {
  static std::mutex mutex;
  // Destroyed (and removed) when the program exits.
  static std::vector<std::unique_ptr<TempDir>> dirs;
  std::lock_guard<std::mutex> lock(mutex);
  dirs.push_back(std::make_unique<TempDir>(name));
  return dirs.back()->path();
}

int RunCommand(const std::string& command) {
  const int status = std::system(command.c_str());
  if (status == -1) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool PathExists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace bailando::testing
