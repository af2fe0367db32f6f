// Admission control: slots, wait queue, draining.
#include "service/scheduling/admission.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace bailando::service {

Admission::Admission(Limits limits) : limits_(limits) {}

absl::StatusOr<Admission::Placement> Admission::Admit(uint64_t stream_id) {
  std::lock_guard<std::mutex> lock(mu_);
  if (draining_) return absl::UnavailableError("server is shutting down; retry on another replica");
  // A free slot goes to the queue first (the queue is only non-empty while every slot is taken).
  if (active_ < limits_.max_active && waiting_.empty()) {
    ++active_;
    return Placement::kActive;
  }
  if (static_cast<int>(waiting_.size()) < limits_.max_queued) {
    waiting_.push_back(stream_id);
    return Placement::kQueued;
  }
  return absl::ResourceExhaustedError(
      absl::StrCat("server is at capacity: ", active_, " active streams (max ", limits_.max_active,
                   ") and ", waiting_.size(), " queued (max ", limits_.max_queued, ")"));
}

std::optional<uint64_t> Admission::Release() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!waiting_.empty()) {  // the slot passes straight to the oldest waiting stream
    const uint64_t next = waiting_.front();
    waiting_.pop_front();
    return next;
  }
  if (active_ > 0) --active_;
  if (active_ == 0) idle_cv_.notify_all();
  return std::nullopt;
}

bool Admission::Withdraw(uint64_t stream_id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = std::find(waiting_.begin(), waiting_.end(), stream_id);
  if (it == waiting_.end()) return false;
  waiting_.erase(it);
  if (active_ == 0 && waiting_.empty()) idle_cv_.notify_all();
  return true;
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
  const auto idle = [&] { return active_ == 0 && waiting_.empty(); };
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
  return static_cast<int>(waiting_.size());
}

}  // namespace bailando::service
