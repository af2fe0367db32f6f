// Admission control: a fixed number of active stream slots, a bounded queue of streams waiting for
// one, a per-client limit, and draining. Knows streams only by id and client key, so it can be
// tested alone.
//
// Fairness: each client (a bearer token) holds at most `max_per_client` streams, active and queued
// together, so no client can fill the queue alone (the one anonymous client of a server without
// tokens is every caller at once, so the limit does not apply to it: it would only shrink the
// server); and a freed slot goes to the clients with queued streams in turn (round robin,
// each client's own streams oldest first), so one client's queued streams never make another
// client's wait behind all of them.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace bailando::service {

class Admission {
 public:
  struct Limits {
    int max_active = 32;
    int max_queued = 64;
    // Streams (active + queued) one token may hold at once; 0 = no limit. Not applied to
    // kAnonymousClient.
    int max_per_client = 0;
  };
  enum class Placement { kActive, kQueued };
  // Why Admit() refused a stream (the `reason` label of bailando_rejections_total: RefusalLabel).
  enum class Refusal { kNone, kDraining, kFull, kClientLimit };
  static const char* RefusalLabel(Refusal refusal);

  // The client of every stream when the server has no tokens. Tokens are never empty.
  static constexpr char kAnonymousClient[] = "";

  explicit Admission(Limits limits);

  // kActive: the stream holds a slot now. kQueued: it waits; a later Release() hands it the slot.
  // RESOURCE_EXHAUSTED when `client` already holds max_per_client streams (naming the limit) or
  // when the slots and the queue are full, UNAVAILABLE while draining; `*refusal` (optional)
  // says which. `client` is only compared, never printed (it may be a token).
  absl::StatusOr<Placement> Admit(uint64_t stream_id, const std::string& client = kAnonymousClient,
                                  Refusal* refusal = nullptr);
  // The active stream `stream_id` ended: frees its slot and returns the queued stream that takes
  // it over, if any (the next client in turn, its oldest stream).
  std::optional<uint64_t> Release(uint64_t stream_id);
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
  // Streams (active + queued) `client` holds.
  int held_by(const std::string& client) const;

 private:
  struct Client {
    int held = 0;                  // active + queued
    std::deque<uint64_t> waiting;  // its queued streams, oldest first
  };
  // With mu_ held: forgets `stream_id` as one of its client's streams.
  void ForgetLocked(uint64_t stream_id);
  // With mu_ held: removes and returns the queued stream whose turn it is.
  uint64_t PopNextWaitingLocked();
  void NotifyIfIdleLocked();

  const Limits limits_;
  mutable std::mutex mu_;
  std::condition_variable idle_cv_;
  int active_ = 0;
  int queued_ = 0;
  bool draining_ = false;
  std::unordered_map<std::string, Client> clients_;      // clients holding a stream
  std::unordered_map<uint64_t, std::string> client_of_;  // every held stream's client
  std::deque<std::string> turns_;  // clients with queued streams, the next slot's first
};

}  // namespace bailando::service
