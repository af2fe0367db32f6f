// Admission control: slots, the per-client limit, the round-robin wait queue, draining.
#include "service/scheduling/admission.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace bailando::service {

const char* Admission::RefusalLabel(Refusal refusal) {
  switch (refusal) {
    case Refusal::kDraining:
      return "draining";
    case Refusal::kFull:
      return "queue_full";
    case Refusal::kClientLimit:
      return "token_limit";
    case Refusal::kNone:
      break;
  }
  return "none";
}

Admission::Admission(Limits limits) : limits_(limits) {}

absl::StatusOr<Admission::Placement> Admission::Admit(uint64_t stream_id, const std::string& client,
                                                      Refusal* refusal) {
  const auto refuse = [refusal](Refusal why, absl::Status status) {
    if (refusal != nullptr) *refusal = why;
    return status;
  };
  std::lock_guard<std::mutex> lock(mu_);
  if (draining_) {
    return refuse(Refusal::kDraining,
                  absl::UnavailableError("server is shutting down; retry on another replica"));
  }
  auto found = clients_.find(client);
  const int held = found == clients_.end() ? 0 : found->second.held;
  if (limits_.max_per_client > 0 && client != kAnonymousClient && held >= limits_.max_per_client) {
    return refuse(Refusal::kClientLimit,
                  absl::ResourceExhaustedError(absl::StrCat(
                      "this token already holds ", held, " streams (max_streams_per_token ",
                      limits_.max_per_client, "): retry when one of them ends")));
  }
  // A free slot goes to the queue first (the queue is only non-empty while every slot is taken).
  Placement placement;
  if (active_ < limits_.max_active && queued_ == 0) {
    ++active_;
    placement = Placement::kActive;
  } else if (queued_ < limits_.max_queued) {
    Client& queued_client = clients_[client];
    if (queued_client.waiting.empty()) turns_.push_back(client);
    queued_client.waiting.push_back(stream_id);
    ++queued_;
    placement = Placement::kQueued;
  } else {
    return refuse(Refusal::kFull, absl::ResourceExhaustedError(absl::StrCat(
                                      "server is at capacity: ", active_, " active streams (max ",
                                      limits_.max_active, ") and ", queued_, " queued (max ",
                                      limits_.max_queued, ")")));
  }
  ++clients_[client].held;
  client_of_[stream_id] = client;
  if (refusal != nullptr) *refusal = Refusal::kNone;
  return placement;
}

void Admission::ForgetLocked(uint64_t stream_id) {
  auto owner = client_of_.find(stream_id);
  if (owner == client_of_.end()) return;
  auto client = clients_.find(owner->second);
  if (client != clients_.end() && --client->second.held <= 0 && client->second.waiting.empty()) {
    clients_.erase(client);
  }
  client_of_.erase(owner);
}

uint64_t Admission::PopNextWaitingLocked() {
  const std::string client = turns_.front();
  turns_.pop_front();
  std::deque<uint64_t>& waiting = clients_[client].waiting;
  const uint64_t next = waiting.front();
  waiting.pop_front();
  if (!waiting.empty()) turns_.push_back(client);  // its next stream waits for its next turn
  --queued_;
  return next;
}

std::optional<uint64_t> Admission::Release(uint64_t stream_id) {
  std::lock_guard<std::mutex> lock(mu_);
  ForgetLocked(stream_id);
  if (queued_ > 0) return PopNextWaitingLocked();  // the slot passes straight to it
  if (active_ > 0) --active_;
  NotifyIfIdleLocked();
  return std::nullopt;
}

bool Admission::Withdraw(uint64_t stream_id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto owner = client_of_.find(stream_id);
  if (owner == client_of_.end()) return false;
  auto client = clients_.find(owner->second);
  if (client == clients_.end()) return false;
  std::deque<uint64_t>& waiting = client->second.waiting;
  auto it = std::find(waiting.begin(), waiting.end(), stream_id);
  if (it == waiting.end()) return false;  // active, not queued
  waiting.erase(it);
  --queued_;
  if (waiting.empty()) turns_.erase(std::find(turns_.begin(), turns_.end(), owner->second));
  ForgetLocked(stream_id);
  NotifyIfIdleLocked();
  return true;
}

void Admission::NotifyIfIdleLocked() {
  if (active_ == 0 && queued_ == 0) idle_cv_.notify_all();
}

void Admission::StartDraining() {
  std::lock_guard<std::mutex> lock(mu_);
  draining_ = true;
}

bool Admission::draining() const {
  std::lock_guard<std::mutex> lock(mu_);
  return draining_;
}

bool Admission::WaitUntilIdle(absl::Duration timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  const auto idle = [&] { return active_ == 0 && queued_ == 0; };
  // Clamped: steady_clock::now() + an "infinite" chrono duration would overflow.
  const absl::Duration bounded = std::min(timeout, absl::Hours(24 * 365));
  return idle_cv_.wait_for(lock, absl::ToChronoNanoseconds(bounded), idle);
}

int Admission::active() const {
  std::lock_guard<std::mutex> lock(mu_);
  return active_;
}

int Admission::queued() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queued_;
}

int Admission::held_by(const std::string& client) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto found = clients_.find(client);
  return found == clients_.end() ? 0 : found->second.held;
}

}  // namespace bailando::service
