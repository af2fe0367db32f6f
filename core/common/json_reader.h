// Reading JSON objects field by field with errors that name the file and the key path, and that
// refuse keys nobody reads (a typo must not silently fall back to a default). The one JSON reader
// of the project: model configs, training configs, corpus files, request bodies.
//
//   ASSIGN_OR_RETURN(nlohmann::json root, ParseJson(text, "config.json"));
//   ASSIGN_OR_RETURN(JsonObjectReader reader, JsonObjectReader::Of(root, "config.json"));
//   RETURN_IF_ERROR(reader.Read("name", &name));             // required
//   RETURN_IF_ERROR(reader.ReadOptional("seed", &seed));     // left as is when absent or null
//   RETURN_IF_ERROR(reader.Finish());                        // unknown keys are errors
//
// Messages read "<source>: '<path.key>' <what>", e.g. "config.json: 'gpt.n_head' must be an
// integer".
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "nlohmann/json.hpp"

namespace bailando {

// Parses JSON text; invalid text is INVALID_ARGUMENT naming `source` and the byte offset.
absl::StatusOr<nlohmann::json> ParseJson(absl::string_view text, absl::string_view source);
// ReadFile + ParseJson (errors as in core/common/file_io.h).
absl::StatusOr<nlohmann::json> ReadJsonFile(const std::string& path);

class JsonObjectReader {
 public:
  // Fails unless `value` is an object. `path` is the key path of `value` inside the document
  // ("" for the top level).
  static absl::StatusOr<JsonObjectReader> Of(const nlohmann::json& value, std::string source,
                                             std::string path = "");

  // Required fields: missing (or null) is an error. Integers accept integral floats (1.0);
  // doubles must be finite.
  absl::Status Read(absl::string_view key, int64_t* out);
  absl::Status Read(absl::string_view key, uint64_t* out);
  absl::Status Read(absl::string_view key, int* out);
  absl::Status Read(absl::string_view key, double* out);
  absl::Status Read(absl::string_view key, bool* out);
  absl::Status Read(absl::string_view key, std::string* out);
  absl::Status Read(absl::string_view key, std::vector<int>* out);
  absl::Status Read(absl::string_view key, std::vector<int64_t>* out);
  absl::Status Read(absl::string_view key, std::vector<double>* out);
  absl::Status Read(absl::string_view key, std::vector<std::string>* out);
  absl::Status Read(absl::string_view key, std::vector<bool>* out);

  // Optional fields: `*out` keeps its value when the key is absent or null.
  template <typename T>
  absl::Status ReadOptional(absl::string_view key, T* out) {
    if (Find(key) == nullptr) return absl::OkStatus();
    return Read(key, out);
  }
  template <typename T>
  absl::Status ReadOptional(absl::string_view key, std::optional<T>* out) {
    if (Find(key) == nullptr) return absl::OkStatus();
    T value{};
    absl::Status status = Read(key, &value);
    if (status.ok()) *out = std::move(value);
    return status;
  }

  // A nested object (required / optional).
  absl::StatusOr<JsonObjectReader> Object(absl::string_view key);
  absl::StatusOr<std::optional<JsonObjectReader>> OptionalObject(absl::string_view key);
  // The raw value (nullptr when absent or null); marks the key as read.
  const nlohmann::json* Find(absl::string_view key);
  bool Has(absl::string_view key) { return Find(key) != nullptr; }

  // Keys that are allowed but not read here (read elsewhere, or carried for other tools).
  void Ignore(absl::string_view key) { seen_.insert(std::string(key)); }
  // Allows every key not read (files that carry data this reader does not need).
  void IgnoreOtherKeys() { ignore_others_ = true; }
  // INVALID_ARGUMENT naming the first key that was neither read nor ignored.
  absl::Status Finish() const;

  // An INVALID_ARGUMENT for `key` in the message format above ("'path.key' what").
  absl::Status Error(absl::string_view key, absl::string_view what) const;
  std::string KeyPath(absl::string_view key) const;
  const std::string& source() const { return source_; }

 private:
  JsonObjectReader(const nlohmann::json* object, std::string source, std::string path)
      : object_(object), source_(std::move(source)), path_(std::move(path)) {}
  const nlohmann::json& Required(absl::string_view key, absl::Status* status);
  template <typename T>
  absl::Status ReadList(absl::string_view key, std::vector<T>* out);

  const nlohmann::json* object_;  // not owned; outlives the reader
  std::string source_;
  std::string path_;
  std::set<std::string, std::less<>> seen_;
  bool ignore_others_ = false;
};

}  // namespace bailando
