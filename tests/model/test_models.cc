// Test model directories: conversion of the fixture, init-model, temporary directories.
#include "tests/model/test_models.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace bailando::testing {
namespace {

std::string& ProcessTempRoot() {
  static std::string root = [] {
    std::string dir = absl::StrCat(BAILANDO_BINARY_DIR, "/test-tmp/model-", getpid());
    std::filesystem::create_directories(dir);
    return dir;
  }();
  return root;
}

// Removes this process's temporary directories when the test program ends.
class TempCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(ProcessTempRoot(), ec);
  }
};
const ::testing::Environment* const kCleanup = ::testing::AddGlobalTestEnvironment(new TempCleanup);

std::mutex& Mutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

std::string FixturePath(const std::string& name) {
  return absl::StrCat(BAILANDO_FIXTURES_DIR, "/bailando-tiny/", name);
}

std::string TempDir(const std::string& name) {
  std::string dir = absl::StrCat(ProcessTempRoot(), "/", name);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir);
  return dir;
}

int RunCommand(const std::string& command) {
  int status = std::system(command.c_str());
  if (status == -1) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string BailandoBinary() { return absl::StrCat(BAILANDO_BINARY_DIR, "/bin/bailando"); }

std::string ConvertedFixtureModel() {
  std::lock_guard<std::mutex> lock(Mutex());
  static std::string dir;
  if (!dir.empty()) return dir;
  std::string out = TempDir("bailando-tiny");
  // first_codes.npy = [19, 25]: the start codes the fixture's sampler used.
  std::string command = absl::StrCat(BAILANDO_PYTHON, " ", BAILANDO_SOURCE_DIR, "/tools/convert_bailando_checkpoint.py",
                                     " --vqvae ", FixturePath("vqvae.pt"), " --gpt ", FixturePath("gpt.pt"),
                                     " --config ", FixturePath("config.yaml"), " --start-codes 19,25 --out ", out);
  int rc = RunCommand(command);
  EXPECT_EQ(rc, 0) << command;
  if (rc != 0) return "";
  dir = out;
  return dir;
}

std::string TinyRandomModel(int seed) {
  std::lock_guard<std::mutex> lock(Mutex());
  static std::map<int, std::string> dirs;
  if (auto it = dirs.find(seed); it != dirs.end()) return it->second;
  std::string out = TempDir(absl::StrCat("tiny-random-", seed));
  std::string command = absl::StrCat(BailandoBinary(), " init-model --config ", BAILANDO_SOURCE_DIR,
                                     "/tests/model/data/tiny_config.json --seed ", seed, " --out ", out);
  int rc = RunCommand(command);
  EXPECT_EQ(rc, 0) << command;
  if (rc != 0) return "";
  dirs[seed] = out;
  return out;
}

}  // namespace bailando::testing
