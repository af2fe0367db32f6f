// Generation and cleanup of the tiny test corpus.
#include "tests/train/tiny_corpus.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "core/corpus/corpus_writer.h"
#include "tests/support/temp_dir.h"

namespace bailando::train::testing {
namespace fs = std::filesystem;
namespace {

const fs::path& Root() {
  static const fs::path root = bailando::testing::ProcessTempDir("train");
  return root;
}

}  // namespace

const std::string& TinyCorpusDir() {
  static const std::string dir = [] {
    corpus::CorpusOptions options;
    options.out_dir = (Root() / "corpus").string();
    options.seed = 11;
    options.num_train_clips = 2;
    options.num_heldout_clips = 1;
    options.min_seconds = 9;
    options.max_seconds = 11;
    options.threads = 2;
    auto index = corpus::GenerateCorpus(options);
    if (!index.ok()) {
      std::cerr << "tiny corpus: " << index.status() << "\n";
      std::abort();
    }
    return options.out_dir;
  }();
  return dir;
}

std::string ScratchDir(const std::string& name) {
  fs::path p = Root() / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string TinyConfigPath() {
  return std::string(BAILANDO_SOURCE_DIR) + "/tests/train/data/tiny_train.json";
}

}  // namespace bailando::train::testing
