// Writes a float32 .npy file of shape (rows, *row_shape) row by row as data arrives: a fixed
// 128-byte v1.0 header (room for any row count) is rewritten with the final count on Close().
// Data goes to "<path>.partial", renamed to <path> only by a successful Close(), so a failed or
// interrupted download never leaves a file that looks complete.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"

namespace bailando::client {

class NpyStreamWriter {
 public:
  NpyStreamWriter() = default;
  ~NpyStreamWriter();  // Abort() unless closed
  NpyStreamWriter(const NpyStreamWriter&) = delete;
  NpyStreamWriter& operator=(const NpyStreamWriter&) = delete;

  // row_shape: e.g. {24, 3} for joints.
  absl::Status Open(const std::string& path, std::vector<int64_t> row_shape);
  // Appends whole rows (values.size() a multiple of the row size).
  absl::Status Append(absl::Span<const float> values);
  absl::Status Close();  // final header, flush, rename
  void Abort();          // removes the partial file
  int64_t rows() const { return rows_; }

 private:
  absl::Status WriteHeader();

  std::string path_;
  std::string partial_path_;
  std::vector<int64_t> row_shape_;
  int64_t row_size_ = 0;
  int64_t rows_ = 0;
  std::FILE* file_ = nullptr;
};

// The 128-byte .npy v1.0 header for float32 C-order data of `shape`.
std::string NpyFloat32Header(const std::vector<int64_t>& shape);

}  // namespace bailando::client
