// A tiny synthetic corpus for the training tests: 2 training clips and 1 held-out clip of about
// 10 s with features, generated once per test process (about 10-20 s on 2 cores).
#pragma once

#include <string>

namespace bailando::train::testing {

// The corpus directory (created on first use, removed at exit).
const std::string& TinyCorpusDir();
// A fresh empty scratch directory under the process's temporary folder.
std::string ScratchDir(const std::string& name);
// tests/train/data/tiny_train.json (model + training config).
std::string TinyConfigPath();

}  // namespace bailando::train::testing
