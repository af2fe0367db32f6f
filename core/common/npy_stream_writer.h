// Writes a float32 .npy file of shape (rows, *row_shape) row by row as data arrives (a dance
// streamed from the server, say): a 128-byte header, with room for any row count, is rewritten
// with the final count on Close(). Nothing appears at the path before a successful Close(), so a
// failed or interrupted stream never leaves a file that looks complete (AtomicFileWriter).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/common/file_io.h"

namespace bailando {

class NpyStreamWriter {
 public:
  // row_shape: e.g. {24, 3} for joints.
  absl::Status Open(const std::string& path, std::vector<int64_t> row_shape);
  // Appends whole rows (values.size() a multiple of the row size).
  absl::Status Append(absl::Span<const float> values);
  absl::Status Close();  // final header, then the file appears at the path
  void Abort();          // drops what was written
  int64_t rows() const { return rows_; }

 private:
  std::optional<AtomicFileWriter> file_;
  std::vector<int64_t> row_shape_;
  int64_t row_size_ = 0;
  int64_t rows_ = 0;
};

}  // namespace bailando
