// Model directories for the model tests: the bailando-tiny fixture converted by the project's
// converter, and seeded random models written by `bailando init-model`. No LibTorch here.
#pragma once

#include <string>

namespace bailando::testing {

// Fixture files: ../shared/fixtures/bailando-tiny/<name>.
std::string FixturePath(const std::string& name);
// A fresh directory under the build tree for this test process (removed at exit).
std::string TempDir(const std::string& name);
// Runs a shell command, returns its exit status (-1 if it could not run). Output goes to the log.
int RunCommand(const std::string& command);
// The fixture checkpoints converted once per process with tools/convert_bailando_checkpoint.py
// (start codes from first_codes.npy). Fails the calling test (and returns "") if conversion fails.
std::string ConvertedFixtureModel();
// `bailando init-model` of tests/model/data/tiny_config.json (bailando-tiny sizes) with `seed`.
std::string TinyRandomModel(int seed);
// Path of the `bailando` binary of this build.
std::string BailandoBinary();

}  // namespace bailando::testing
