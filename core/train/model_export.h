// Re-storing a model directory in another weight dtype (the shipped demo model is F16: half the
// size, widened to F32 by the loader), with a check that the copy loads and how much it rounds.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "core/model/safetensors.h"

namespace bailando::train {

// Loads `model_dir`, optionally renames the config, saves it to `out_dir` in `storage`, reloads the
// result and compares. Returns a one-line summary (parameters, file size, largest rounding error).
absl::StatusOr<std::string> ExportModel(const std::string& model_dir, const std::string& out_dir,
                                        model::TensorDtype storage, const std::string& name);

}  // namespace bailando::train
