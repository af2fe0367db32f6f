// Reading and writing NumPy .npy files (format versions 1.0-3.0), fully validated.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace bailando {

// Element types the project reads; anything else is rejected with a message naming the descr.
enum class NpyDtype { kFloat32, kFloat64, kInt64, kInt32, kInt16, kUInt8, kBool };

const char* NpyDtypeName(NpyDtype dtype);  // numpy's name: "float32", "int64", ...
size_t NpyDtypeSize(NpyDtype dtype);

// An array as stored: C-order little-endian bytes plus dtype and shape. Fortran-order files are
// transposed to C order on read, so `data` is always C order.
struct NpyArray {
  NpyDtype dtype = NpyDtype::kFloat32;
  std::vector<int64_t> shape;
  std::vector<uint8_t> data;

  int64_t num_elements() const;
  std::string ShapeString() const;  // "(64, 438)"

  // Element-wise conversions (any numeric dtype). Integers -> float are exact up to 2^24 / 2^53.
  std::vector<float> ToFloat() const;
  std::vector<double> ToDouble() const;
  // Fails if a floating value is not an integer or out of int64 range.
  absl::StatusOr<std::vector<int64_t>> ToInt64() const;
};

// Parses .npy bytes. Errors name what is wrong (magic, header, dtype, shape, truncation at a byte
// offset). Never reads past `bytes`.
absl::StatusOr<NpyArray> ParseNpy(absl::Span<const uint8_t> bytes);
absl::StatusOr<NpyArray> ReadNpy(const std::string& path);

// Serialises to .npy v1.0 (v2.0 if the header needs it) bytes / a file.
std::vector<uint8_t> SerializeNpy(const NpyArray& array);
absl::Status WriteNpy(const std::string& path, const NpyArray& array);

// Convenience constructors copying typed data.
NpyArray MakeNpy(absl::Span<const float> values, std::vector<int64_t> shape);
NpyArray MakeNpy(absl::Span<const double> values, std::vector<int64_t> shape);
NpyArray MakeNpy(absl::Span<const int64_t> values, std::vector<int64_t> shape);

}  // namespace bailando
