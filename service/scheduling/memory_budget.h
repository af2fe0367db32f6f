// The memory budget of buffered input (--max_buffered_bytes): audio and feature bytes held for
// streams, whole-file requests and feature extractions, across all calls. Per-call limits
// (max_audio_bytes) bound one call; this bounds their sum, so that many calls at their limit
// cannot take the process past its memory limit (deploy/k8s sizes the pod from it).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>

#include "absl/status/status.h"

namespace bailando::service {

class MemoryBudget {
 public:
  explicit MemoryBudget(int64_t limit_bytes) : limit_(limit_bytes) {}
  int64_t used() const { return used_.load(); }
  int64_t limit() const { return limit_; }

  // One call's share: grows with what the call buffers, released as a whole when destroyed (or
  // in part, for input the call no longer holds: a live stream's processed PCM).
  class Share {
   public:
    explicit Share(MemoryBudget* budget) : budget_(budget) {}
    ~Share();
    Share(const Share&) = delete;
    Share& operator=(const Share&) = delete;
    // RESOURCE_EXHAUSTED (naming max_buffered_bytes) when the budget cannot take `bytes` more;
    // then nothing is added.
    absl::Status Add(int64_t bytes);
    // Gives back min(bytes, this share's bytes): what the call has let go of.
    void Release(int64_t bytes);
    int64_t bytes() const { return bytes_; }

   private:
    MemoryBudget* const budget_;
    int64_t bytes_ = 0;
  };

 private:
  const int64_t limit_;
  std::atomic<int64_t> used_{0};
};

}  // namespace bailando::service
