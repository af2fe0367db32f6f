// The model repository on disk: ROOT/<name>/<version>/ folders (each a model directory:
// config.json + weights), what a re-read finds, and the "name" / "name:version" a client asks for.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace bailando::service {

// One version folder found in the repository.
struct ModelVersionDir {
  std::string name;  // the model's folder name
  int64_t version = 0;
  std::string path;  // the version folder (what DanceModel::Load reads)
  // The folder's files: their bytes, and a fingerprint (names, sizes, modification times) that
  // changes when a file does, so that a version that failed to load is retried once it is fixed
  // (e.g. a copy that was still being written).
  int64_t bytes = 0;
  std::string fingerprint;
};

// Every ROOT/<name>/<version>/ whose <name> is a model name (ValidModelName) and whose <version>
// is a positive integer without leading zeros; anything else (files, hidden folders such as a
// copy being staged, ".2-incoming", other names) is skipped. Sorted by name, then version.
// NOT_FOUND / INVALID_ARGUMENT when ROOT is missing or not a folder.
absl::StatusOr<std::vector<ModelVersionDir>> ScanModelRepository(const std::string& root);

// What --model_dir means: a repository of that one folder as version 1 of `name`.
ModelVersionDir SingleModelVersion(const std::string& dir, const std::string& name);

// Letters, digits, '.', '_' and '-', 1..128 of them, not starting with '.' (no ':', which
// separates the version, and no '/').
bool ValidModelName(absl::string_view name);

// GenerateOptions.model / GetModelInfoRequest.model: "" (the default model), "name" or
// "name:version". INVALID_ARGUMENT naming `field` for anything else.
struct ModelSelector {
  std::string name;                // empty: the default model
  std::optional<int64_t> version;  // unset: the newest READY version
};
absl::StatusOr<ModelSelector> ParseModelSelector(absl::string_view text, absl::string_view field);

}  // namespace bailando::service
