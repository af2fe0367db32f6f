// Reading the model repository's folder tree.
#include "service/models/model_repository.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace bailando::service {
namespace {

namespace fs = std::filesystem;

// A version folder name: a positive integer without leading zeros ("2", not "02" or "0").
std::optional<int64_t> VersionNumber(const std::string& folder) {
  if (folder.empty() || folder.size() > 18 || folder[0] == '0') return std::nullopt;
  for (char c : folder) {
    if (!absl::ascii_isdigit(static_cast<unsigned char>(c))) return std::nullopt;
  }
  int64_t version = 0;
  if (!absl::SimpleAtoi(folder, &version)) return std::nullopt;
  return version;
}

// The regular files directly in `dir` (a model directory has no subfolders that matter).
void MeasureFiles(const fs::path& dir, ModelVersionDir* out) {
  std::error_code error;
  std::vector<std::string> parts;
  for (const fs::directory_entry& file : fs::directory_iterator(dir, error)) {
    std::error_code file_error;
    if (!file.is_regular_file(file_error)) continue;
    const uintmax_t size = file.file_size(file_error);
    const auto modified = file.last_write_time(file_error).time_since_epoch().count();
    if (file_error) continue;
    out->bytes += static_cast<int64_t>(size);
    parts.push_back(absl::StrCat(file.path().filename().string(), ":", size, ":", modified));
  }
  std::sort(parts.begin(), parts.end());
  for (const std::string& part : parts) absl::StrAppend(&out->fingerprint, part, ";");
}

}  // namespace

bool ValidModelName(absl::string_view name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

absl::StatusOr<std::vector<ModelVersionDir>> ScanModelRepository(const std::string& root) {
  std::error_code error;
  if (!fs::exists(root, error)) {
    return absl::NotFoundError(absl::StrCat("model repository '", root, "' does not exist"));
  }
  if (!fs::is_directory(root, error)) {
    return absl::InvalidArgumentError(
        absl::StrCat("model repository '", root, "' is not a folder"));
  }
  std::vector<ModelVersionDir> found;
  for (const fs::directory_entry& model : fs::directory_iterator(root, error)) {
    const std::string name = model.path().filename().string();
    std::error_code model_error;
    if (!ValidModelName(name) || !model.is_directory(model_error)) continue;
    for (const fs::directory_entry& version : fs::directory_iterator(model.path(), model_error)) {
      std::error_code version_error;
      const std::optional<int64_t> number = VersionNumber(version.path().filename().string());
      if (!number || !version.is_directory(version_error)) continue;
      ModelVersionDir dir;
      dir.name = name;
      dir.version = *number;
      dir.path = version.path().string();
      MeasureFiles(version.path(), &dir);
      found.push_back(std::move(dir));
    }
  }
  if (error) {
    return absl::DataLossError(
        absl::StrCat("model repository '", root, "': cannot list it: ", error.message()));
  }
  std::sort(found.begin(), found.end(), [](const ModelVersionDir& a, const ModelVersionDir& b) {
    return std::tie(a.name, a.version) < std::tie(b.name, b.version);
  });
  return found;
}

ModelVersionDir SingleModelVersion(const std::string& dir, const std::string& name) {
  ModelVersionDir version;
  version.name = name;
  version.version = 1;
  version.path = dir;
  MeasureFiles(dir, &version);
  return version;
}

absl::StatusOr<ModelSelector> ParseModelSelector(absl::string_view text, absl::string_view field) {
  ModelSelector selector;
  if (text.empty()) return selector;
  const size_t colon = text.find(':');
  const absl::string_view name = text.substr(0, colon);
  const auto shown = [&] {
    return text.size() <= 64 ? std::string(text)
                             : absl::StrCat(text.substr(0, 64), "... (", text.size(), " bytes)");
  };
  if (!ValidModelName(name)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " = '", shown(),
                     "': a model name is 1..128 letters, digits, '.', '_' or '-' (not first '.'), "
                     "optionally followed by ':' and a version number"));
  }
  selector.name = std::string(name);
  if (colon == absl::string_view::npos) return selector;
  const std::optional<int64_t> version = VersionNumber(std::string(text.substr(colon + 1)));
  if (!version) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, " = '", shown(), "': the version after ':' must be a positive integer"));
  }
  selector.version = *version;
  return selector;
}

}  // namespace bailando::service
