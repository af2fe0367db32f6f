// Field-by-field JSON object reading (see json_reader.h).
#include "core/common/json_reader.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"

namespace bailando {
namespace {

using Json = nlohmann::json;

// Integral JSON numbers, including floats such as 3.0 (Python's json writes those), exactly.
bool AsInteger(const Json& value, int64_t* out) {
  if (value.is_number_unsigned()) {
    if (value.get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) return false;
    *out = static_cast<int64_t>(value.get<uint64_t>());
    return true;
  }
  if (value.is_number_integer()) {
    *out = value.get<int64_t>();
    return true;
  }
  if (value.is_number_float()) {
    const double d = value.get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::fabs(d) < 9.0e15) {
      *out = static_cast<int64_t>(d);
      return true;
    }
  }
  return false;
}

}  // namespace

absl::StatusOr<Json> ParseJson(absl::string_view text, absl::string_view source) {
  try {
    return Json::parse(text.data(), text.data() + text.size());
  } catch (const Json::parse_error& e) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ": not valid JSON (at byte ", e.byte, ")"));
  } catch (const Json::exception& e) {  // e.g. a number that overflows a double
    return absl::InvalidArgumentError(absl::StrCat(source, ": not valid JSON (", e.what(), ")"));
  }
}

absl::StatusOr<Json> ReadJsonFile(const std::string& path) {
  ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseJson(text, path);
}

absl::StatusOr<JsonObjectReader> JsonObjectReader::Of(const Json& value, std::string source,
                                                      std::string path) {
  if (!value.is_object()) {
    return absl::InvalidArgumentError(
        path.empty() ? absl::StrCat(source, ": the top level must be an object")
                     : absl::StrCat(source, ": '", path, "' must be an object"));
  }
  return JsonObjectReader(&value, std::move(source), std::move(path));
}

std::string JsonObjectReader::KeyPath(absl::string_view key) const {
  return path_.empty() ? std::string(key) : absl::StrCat(path_, ".", key);
}

absl::Status JsonObjectReader::Error(absl::string_view key, absl::string_view what) const {
  return absl::InvalidArgumentError(absl::StrCat(source_, ": '", KeyPath(key), "' ", what));
}

const Json* JsonObjectReader::Find(absl::string_view key) {
  seen_.insert(std::string(key));
  auto it = object_->find(std::string(key));
  return it == object_->end() || it->is_null() ? nullptr : &*it;
}

const Json& JsonObjectReader::Required(absl::string_view key, absl::Status* status) {
  static const Json kNull;
  const Json* value = Find(key);
  if (value == nullptr) {
    *status = Error(key, "is missing");
    return kNull;
  }
  *status = absl::OkStatus();
  return *value;
}

absl::Status JsonObjectReader::Read(absl::string_view key, int64_t* out) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  if (!AsInteger(value, out)) return Error(key, "must be an integer");
  return absl::OkStatus();
}

absl::Status JsonObjectReader::Read(absl::string_view key, uint64_t* out) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  if (value.is_number_unsigned()) {
    *out = value.get<uint64_t>();
    return absl::OkStatus();
  }
  int64_t v = 0;
  if (!AsInteger(value, &v) || v < 0) return Error(key, "must be a non-negative integer");
  *out = static_cast<uint64_t>(v);
  return absl::OkStatus();
}

absl::Status JsonObjectReader::Read(absl::string_view key, int* out) {
  int64_t v = 0;
  RETURN_IF_ERROR(Read(key, &v));
  if (v < INT32_MIN || v > INT32_MAX) return Error(key, "is out of range");
  *out = static_cast<int>(v);
  return absl::OkStatus();
}

absl::Status JsonObjectReader::Read(absl::string_view key, double* out) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  if (!value.is_number() || !std::isfinite(value.get<double>())) {
    return Error(key, "must be a finite number");
  }
  *out = value.get<double>();
  return absl::OkStatus();
}

absl::Status JsonObjectReader::Read(absl::string_view key, bool* out) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  if (!value.is_boolean()) return Error(key, "must be true or false");
  *out = value.get<bool>();
  return absl::OkStatus();
}

absl::Status JsonObjectReader::Read(absl::string_view key, std::string* out) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  if (!value.is_string()) return Error(key, "must be a string");
  *out = value.get<std::string>();
  return absl::OkStatus();
}

template <typename T>
absl::Status JsonObjectReader::ReadList(absl::string_view key, std::vector<T>* out) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  if (!value.is_array()) return Error(key, "must be a list");
  std::vector<T> items;
  items.reserve(value.size());
  for (size_t i = 0; i < value.size(); ++i) {
    const Json& item = value[i];
    const std::string where = absl::StrCat(key, "[", i, "]");
    if constexpr (std::is_same_v<T, std::string>) {
      if (!item.is_string()) return Error(where, "must be a string");
      items.push_back(item.get<std::string>());
    } else if constexpr (std::is_same_v<T, bool>) {
      if (!item.is_boolean()) return Error(where, "must be true or false");
      items.push_back(item.get<bool>());
    } else if constexpr (std::is_integral_v<T>) {
      int64_t v = 0;
      if (!AsInteger(item, &v)) return Error(where, "must be an integer");
      if (v < std::numeric_limits<T>::min() || v > std::numeric_limits<T>::max()) {
        return Error(where, "is out of range");
      }
      items.push_back(static_cast<T>(v));
    } else {
      if (!item.is_number() || !std::isfinite(item.get<double>())) {
        return Error(where, "must be a finite number");
      }
      items.push_back(item.get<T>());
    }
  }
  *out = std::move(items);
  return absl::OkStatus();
}

absl::Status JsonObjectReader::Read(absl::string_view key, std::vector<int>* out) {
  return ReadList(key, out);
}
absl::Status JsonObjectReader::Read(absl::string_view key, std::vector<int64_t>* out) {
  return ReadList(key, out);
}
absl::Status JsonObjectReader::Read(absl::string_view key, std::vector<double>* out) {
  return ReadList(key, out);
}
absl::Status JsonObjectReader::Read(absl::string_view key, std::vector<std::string>* out) {
  return ReadList(key, out);
}
absl::Status JsonObjectReader::Read(absl::string_view key, std::vector<bool>* out) {
  return ReadList(key, out);
}

absl::StatusOr<JsonObjectReader> JsonObjectReader::Object(absl::string_view key) {
  absl::Status status;
  const Json& value = Required(key, &status);
  RETURN_IF_ERROR(status);
  return Of(value, source_, KeyPath(key));
}

absl::StatusOr<std::optional<JsonObjectReader>> JsonObjectReader::OptionalObject(
    absl::string_view key) {
  const Json* value = Find(key);
  if (value == nullptr) return std::optional<JsonObjectReader>();
  ASSIGN_OR_RETURN(JsonObjectReader reader, Of(*value, source_, KeyPath(key)));
  return std::optional<JsonObjectReader>(std::move(reader));
}

absl::Status JsonObjectReader::Finish() const {
  if (ignore_others_) return absl::OkStatus();
  for (auto it = object_->begin(); it != object_->end(); ++it) {
    if (seen_.find(it.key()) == seen_.end()) return Error(it.key(), "is not a known key");
  }
  return absl::OkStatus();
}

}  // namespace bailando
