// Admission control: a fixed number of active stream slots, a bounded FIFO of streams waiting for
// one, and draining. Knows streams only by id, so it can be tested alone.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace bailando::service {

class Admission {
 public:
  struct Limits {
    int max_active = 32;
    int max_queued = 64;
  };
  enum class Placement { kActive, kQueued };

  explicit Admission(Limits limits);

  // kActive: the stream holds a slot now. kQueued: it waits; a later Release() hands it the slot.
  // RESOURCE_EXHAUSTED when the slots and the queue are full, UNAVAILABLE while draining.
  absl::StatusOr<Placement> Admit(uint64_t stream_id);
  // An active stream ended: frees its slot and returns the queued stream (oldest first) that
  // takes it over, if any.
  std::optional<uint64_t> Release();
  // A queued stream gave up (cancelled, deadline) before getting a slot. False if it was not
  // queued.
  bool Withdraw(uint64_t stream_id);

  // New streams get UNAVAILABLE from now on; admitted ones (active and queued) carry on.
  void StartDraining();
  bool draining() const;
  // Blocks until no stream is active or queued, or `timeout` passes; true if idle.
  bool WaitUntilIdle(absl::Duration timeout);

  int active() const;
  int queued() const;

 private:
  const Limits limits_;
  mutable std::mutex mu_;
  std::condition_variable idle_cv_;
  int active_ = 0;
  std::deque<uint64_t> waiting_;
  bool draining_ = false;
};

}  // namespace bailando::service
