// Reading whole files and writing files atomically: the one implementation every layer uses, so
// that the same failure gives the same status code everywhere:
//   missing file or folder -> NOT_FOUND, no permission -> PERMISSION_DENIED, a folder or a file
//   over the caller's size limit -> INVALID_ARGUMENT, disk full -> RESOURCE_EXHAUSTED, other I/O
//   errors
//   -> DATA_LOSS. Every message starts with the path.
#pragma once

#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace bailando {

inline constexpr int64_t kNoSizeLimit = std::numeric_limits<int64_t>::max();

// The whole file as bytes. Files larger than max_bytes are refused before they are read.
absl::StatusOr<std::string> ReadFile(const std::string& path, int64_t max_bytes = kNoSizeLimit);

// Status for a failed system call on `path` (errno `error`), mapped as described above.
absl::Status FileError(const std::string& path, absl::string_view action, int error);

// Writes a file so that readers see either the old file or the complete new one, never a part:
// the bytes go to a temporary file in the same folder, which is renamed over `path` on Commit().
// Destroyed without a successful Commit() (an error, an exception, a cancelled stream), it removes
// the temporary file: no partial output is ever left behind.
class AtomicFileWriter {
 public:
  static absl::StatusOr<AtomicFileWriter> Open(const std::string& path);
  AtomicFileWriter(AtomicFileWriter&& other) noexcept;
  AtomicFileWriter& operator=(AtomicFileWriter&& other) noexcept;
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  ~AtomicFileWriter();

  absl::Status Write(absl::string_view bytes);
  absl::Status Write(const void* data, size_t size) {
    return Write(absl::string_view(static_cast<const char*>(data), size));
  }
  // Rewrites bytes already written (for headers whose content is known only at the end).
  absl::Status WriteAt(int64_t offset, absl::string_view bytes);
  int64_t bytes_written() const { return bytes_written_; }
  // Flushes, closes and renames the temporary file over the target.
  absl::Status Commit();

  const std::string& path() const { return path_; }

 private:
  AtomicFileWriter(std::string path, std::string temporary, std::FILE* file)
      : path_(std::move(path)), temporary_(std::move(temporary)), file_(file) {}
  void Abandon();

  std::string path_;
  std::string temporary_;
  std::FILE* file_ = nullptr;
  int64_t bytes_written_ = 0;
};

// AtomicFileWriter for contents that are in memory already.
absl::Status WriteFileAtomically(const std::string& path, absl::string_view contents);

}  // namespace bailando
