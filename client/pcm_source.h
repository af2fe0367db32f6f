// Raw PCM bytes that arrive over time (stdin, a FIFO, a file), read incrementally by a live
// stream's sender: whatever is there is sent, in any split (the server keeps partial samples).
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace bailando::client {

class PcmByteSource {
 public:
  virtual ~PcmByteSource() = default;
  // Copies up to `capacity` bytes that are available into `buffer`, waiting at most `wait` for the
  // first one. Returns the count; 0 with *end true when the input has ended, 0 with *end false
  // when nothing came within `wait` (ask again). DATA_LOSS on a read error.
  virtual absl::StatusOr<size_t> Read(char* buffer, size_t capacity, absl::Duration wait,
                                      bool* end) = 0;
};

// Reads `fd` (poll + read; a pipe delivers what its writer wrote so far). Does not close it.
std::unique_ptr<PcmByteSource> PcmSourceFromFd(int fd);
// Opens `path` ("-" = stdin) for reading; NOT_FOUND / PERMISSION_DENIED naming it.
absl::StatusOr<std::unique_ptr<PcmByteSource>> OpenPcmSource(const std::string& path);

}  // namespace bailando::client
