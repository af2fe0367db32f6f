// PcmByteSource over a file descriptor: poll for readiness, then one read of what is there.
#include "client/pcm_source.h"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace bailando::client {
namespace {

class FdSource : public PcmByteSource {
 public:
  FdSource(int fd, bool owned) : fd_(fd), owned_(owned) {}
  ~FdSource() override {
    if (owned_) close(fd_);
  }

  absl::StatusOr<size_t> Read(char* buffer, size_t capacity, absl::Duration wait,
                              bool* end) override {
    *end = false;
    if (capacity == 0) return 0;
    pollfd p{fd_, POLLIN, 0};
    const int timeout_ms = static_cast<int>(absl::ToInt64Milliseconds(wait));
    const int ready = poll(&p, 1, timeout_ms < 0 ? 0 : timeout_ms);
    if (ready < 0) {
      if (errno == EINTR) return 0;
      return absl::DataLossError(absl::StrCat("polling the PCM input: ", std::strerror(errno)));
    }
    if (ready == 0) return 0;
    for (;;) {
      const ssize_t n = read(fd_, buffer, capacity);
      if (n > 0) return static_cast<size_t>(n);
      if (n == 0) {
        *end = true;
        return 0;
      }
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
      return absl::DataLossError(absl::StrCat("reading the PCM input: ", std::strerror(errno)));
    }
  }

 private:
  const int fd_;
  const bool owned_;
};

}  // namespace

std::unique_ptr<PcmByteSource> PcmSourceFromFd(int fd) {
  return std::make_unique<FdSource>(fd, /*owned=*/false);
}

absl::StatusOr<std::unique_ptr<PcmByteSource>> OpenPcmSource(const std::string& path) {
  if (path == "-") return PcmSourceFromFd(STDIN_FILENO);
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const std::string message = absl::StrCat(path, ": ", std::strerror(errno));
    if (errno == ENOENT) return absl::NotFoundError(message);
    if (errno == EACCES) return absl::PermissionDeniedError(message);
    return absl::InvalidArgumentError(message);
  }
  return std::unique_ptr<PcmByteSource>(std::make_unique<FdSource>(fd, /*owned=*/true));
}

}  // namespace bailando::client
