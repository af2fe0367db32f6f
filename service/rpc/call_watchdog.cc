// The generation RPCs' time limits (see call_watchdog.h).
#include "service/rpc/call_watchdog.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace bailando::service {

const char* CallLimitName(CallLimit limit) {
  switch (limit) {
    case CallLimit::kOptions:
      return "options";
    case CallLimit::kIdle:
      return "idle";
    case CallLimit::kDuration:
      return "duration";
    case CallLimit::kLiveDuration:
      return "live_duration";
    case CallLimit::kWriteStall:
      return "write_stall";
  }
  return "unknown";
}

namespace {

absl::Status ExpiryStatus(CallLimit limit, const CallLimits& limits) {
  switch (limit) {
    case CallLimit::kOptions:
      return absl::DeadlineExceededError(absl::StrCat("no options message within ",
                                                      absl::FormatDuration(limits.options_timeout),
                                                      " of the call's start (options_timeout)"));
    case CallLimit::kIdle:
      return absl::DeadlineExceededError(absl::StrCat(
          "no input message for ", absl::FormatDuration(limits.idle_timeout),
          " while the input was open (idle_timeout): send input, or half-close when done"));
    case CallLimit::kDuration:
      return absl::DeadlineExceededError(
          absl::StrCat("the stream ran longer than ",
                       absl::FormatDuration(limits.max_stream_duration), " (max_stream_duration)"));
    case CallLimit::kLiveDuration:
      return absl::DeadlineExceededError(
          absl::StrCat("the live stream ran longer than ",
                       absl::FormatDuration(limits.max_live_duration), " (max_live_duration)"));
    case CallLimit::kWriteStall:
      return absl::DeadlineExceededError(
          absl::StrCat("the client read no response for ",
                       absl::FormatDuration(limits.write_stall_timeout), " (write_stall_timeout)"));
  }
  return absl::InternalError("unknown call limit");
}

}  // namespace

void WatchedCall::InputArrived(bool options) {
  std::lock_guard<std::mutex> lock(mu_);
  last_input_ = absl::Now();
  if (options) options_seen_ = true;
}

void WatchedCall::InputClosed() {
  std::lock_guard<std::mutex> lock(mu_);
  input_open_ = false;
}

void WatchedCall::MarkLive() {
  std::lock_guard<std::mutex> lock(mu_);
  live_ = true;
}

void WatchedCall::WriteStarted() {
  std::lock_guard<std::mutex> lock(mu_);
  write_since_ = absl::Now();
}

void WatchedCall::WriteDone() {
  std::lock_guard<std::mutex> lock(mu_);
  write_since_.reset();
}

void WatchedCall::End() {
  std::unique_lock<std::mutex> lock(mu_);
  ended_ = true;
  if (firing_on_ == std::this_thread::get_id()) return;  // ended from inside the callback
  cv_.wait(lock, [&] { return !firing_on_.has_value(); });
}

std::optional<CallLimit> WatchedCall::ExpiredLocked(absl::Time now,
                                                    const CallLimits& limits) const {
  if (write_since_ && now - *write_since_ > limits.write_stall_timeout) {
    return CallLimit::kWriteStall;
  }
  if (!options_seen_ && now - started_ > limits.options_timeout) return CallLimit::kOptions;
  if (options_seen_ && input_open_ && now - last_input_ > limits.idle_timeout) {
    return CallLimit::kIdle;
  }
  if (live_) {
    if (now - started_ > limits.max_live_duration) return CallLimit::kLiveDuration;
  } else if (now - started_ > limits.max_stream_duration) {
    return CallLimit::kDuration;
  }
  return std::nullopt;
}

CallWatchdog::CallWatchdog(CallLimits limits) : limits_(limits), thread_([this] { Run(); }) {}

CallWatchdog::~CallWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

std::shared_ptr<WatchedCall> CallWatchdog::Watch(
    bool expects_input, std::function<void(CallLimit, absl::Status)> on_expiry) {
  std::shared_ptr<WatchedCall> call(
      new WatchedCall(absl::Now(), expects_input, std::move(on_expiry)));
  std::lock_guard<std::mutex> lock(mu_);
  calls_.push_back(call);
  return call;
}

void CallWatchdog::Run() {
  const absl::Duration shortest =
      std::min({limits_.options_timeout, limits_.idle_timeout, limits_.max_stream_duration,
                limits_.max_live_duration, limits_.write_stall_timeout});
  const absl::Duration tick =
      std::clamp(shortest / 4, absl::Milliseconds(10), absl::Milliseconds(250));
  std::unique_lock<std::mutex> lock(mu_);
  while (!stopping_) {
    cv_.wait_for(lock, absl::ToChronoNanoseconds(tick));
    if (stopping_) break;
    std::vector<std::shared_ptr<WatchedCall>> calls = calls_;
    lock.unlock();  // Watch() may run meanwhile; callbacks take the reactors' locks
    const absl::Time now = absl::Now();
    std::vector<WatchedCall*> finished;
    for (const std::shared_ptr<WatchedCall>& call : calls) {
      std::unique_lock<std::mutex> call_lock(call->mu_);
      if (call->ended_) {
        finished.push_back(call.get());
        continue;
      }
      const std::optional<CallLimit> expired = call->ExpiredLocked(now, limits_);
      if (!expired) continue;
      // One callback per call: it ends the call, which is then no longer watched.
      std::function<void(CallLimit, absl::Status)> on_expiry = std::move(call->on_expiry_);
      call->ended_ = true;
      call->firing_on_ = std::this_thread::get_id();
      call_lock.unlock();
      if (on_expiry) on_expiry(*expired, ExpiryStatus(*expired, limits_));
      call_lock.lock();
      call->firing_on_.reset();
      call->cv_.notify_all();
      finished.push_back(call.get());
    }
    lock.lock();
    calls_.erase(std::remove_if(calls_.begin(), calls_.end(),
                                [&](const std::shared_ptr<WatchedCall>& call) {
                                  return std::find(finished.begin(), finished.end(), call.get()) !=
                                         finished.end();
                                }),
                 calls_.end());
  }
}

}  // namespace bailando::service
