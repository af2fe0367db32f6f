// Model folders for the model, generation, tools and service tests: the reference model
// (tests/data/bailando-tiny) converted by the project's converter, and seeded random models
// written by `bailando init-model`. No LibTorch here.
#pragma once

#include <string>

namespace bailando::testing {

// tests/data/bailando-tiny/<name>: the original code's checkpoints and outputs.
std::string ReferenceModelPath(const std::string& name);
// The reference checkpoints converted once per process with tools/convert_bailando_checkpoint.py
// (start codes from first_codes.npy). Fails the calling test (and returns "") if conversion fails.
std::string ConvertedReferenceModel();
// `bailando init-model` of tests/model/data/tiny_config.json (bailando-tiny sizes) with `seed`.
std::string TinyRandomModel(int seed);
// Path of the `bailando` binary of this build.
std::string BailandoBinary();

}  // namespace bailando::testing
