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

// The .npy header (magic, version, length, dict) for C-order data of `dtype` and `shape`, padded
// so that the data starts at a multiple of 64 bytes and at `min_bytes` at least (a streaming
// writer reserves room for a larger row count).
std::string NpyHeader(NpyDtype dtype, const std::vector<int64_t>& shape, size_t min_bytes = 0);

// Serialises to .npy v1.0 (v2.0 if the header needs it) bytes / a file (written atomically).
std::vector<uint8_t> SerializeNpy(const NpyArray& array);
absl::Status WriteNpy(const std::string& path, const NpyArray& array);

// A float32 or float64 array of `rows` rows of shape `row_shape` (the flattened row is accepted
// too: (T, 72) for a (24, 3) row), read as float32 with every value finite. Errors
// (INVALID_ARGUMENT) name the path and, for a bad value, its row and column.
struct FloatRows {
  int64_t rows = 0;
  std::vector<float> values;  // rows x prod(row_shape), row-major
};
absl::StatusOr<FloatRows> ReadFloatRows(const std::string& path,
                                        const std::vector<int64_t>& row_shape, int64_t min_rows);

// Convenience constructors copying typed data.
NpyArray MakeNpy(absl::Span<const float> values, std::vector<int64_t> shape);
NpyArray MakeNpy(absl::Span<const double> values, std::vector<int64_t> shape);
NpyArray MakeNpy(absl::Span<const int64_t> values, std::vector<int64_t> shape);

}  // namespace bailando
