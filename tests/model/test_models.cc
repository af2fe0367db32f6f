// Test model folders: the converted reference model and seeded random models.
#include "tests/model/test_models.h"

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando::testing {
namespace {

std::mutex& Mutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

std::string ReferenceModelPath(const std::string& name) {
  return TestDataPath(absl::StrCat("bailando-tiny/", name));
}

std::string BailandoBinary() { return absl::StrCat(BAILANDO_BINARY_DIR, "/bin/bailando"); }

std::string ConvertedReferenceModel() {
  std::lock_guard<std::mutex> lock(Mutex());
  static std::string dir;
  if (!dir.empty()) return dir;
  std::string out = ProcessTempDir("bailando-tiny");
  // first_codes.npy = [19, 25]: the start codes the reference sampler used.
  std::string command = absl::StrCat(
      BAILANDO_PYTHON, " ", BAILANDO_SOURCE_DIR, "/tools/convert_bailando_checkpoint.py",
      " --vqvae ", ReferenceModelPath("vqvae.pt"), " --gpt ", ReferenceModelPath("gpt.pt"),
      " --config ", ReferenceModelPath("config.yaml"), " --start-codes 19,25 --out ", out);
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
  std::string out = ProcessTempDir(absl::StrCat("tiny-random-", seed));
  std::string command =
      absl::StrCat(BailandoBinary(), " init-model --config ", BAILANDO_SOURCE_DIR,
                   "/tests/model/data/tiny_config.json --seed ", seed, " --out ", out);
  int rc = RunCommand(command);
  EXPECT_EQ(rc, 0) << command;
  if (rc != 0) return "";
  dirs[seed] = out;
  return out;
}

}  // namespace bailando::testing
