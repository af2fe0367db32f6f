// The time limits of the generation RPCs (docs/service.md, "Time limits"): a call that has not
// sent its options, a stream whose input stays open without a message, a stream that runs too
// long (a live one: its own, longer limit), and a write the client does not read. Deadlines only
// bound what a client asks for; these bound what a client can hold: without them, a few connections
// keep every slot forever.
//
// One thread checks every watched call each tick (limits / 4, at most 250 ms); an expired call
// gets one callback, on that thread, and is then no longer watched.
#pragma once

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"

namespace bailando::service {

// Which limit a call passed (also the label of bailando_timeouts_total).
enum class CallLimit { kOptions, kIdle, kDuration, kLiveDuration, kWriteStall };
// "options", "idle", "duration", "live_duration", "write_stall"
const char* CallLimitName(CallLimit limit);

struct CallLimits {
  absl::Duration options_timeout;      // from the call's start to its options message
  absl::Duration idle_timeout;         // between input messages while the input is open
  absl::Duration max_stream_duration;  // from the call's start to its end
  absl::Duration max_live_duration;    // the same for a live (PCM) stream, instead
  absl::Duration write_stall_timeout;  // one response message waiting for the client to read
};

// A watched call's clock. The reactor reports its events; the watchdog reads them.
class WatchedCall {
 public:
  void InputArrived(bool options);  // a request message (options = it carried the options)
  void InputClosed();               // half-close: no more input expected
  void MarkLive();                  // its options made it a live (PCM) stream
  void WriteStarted();
  void WriteDone();
  // The call is over: no callback starts after this returns, and a running one has returned
  // (unless it is this thread's own, which then ends the call itself).
  void End();

 private:
  friend class CallWatchdog;
  WatchedCall(absl::Time now, bool expects_input,
              std::function<void(CallLimit, absl::Status)> on_expiry)
      : started_(now),
        last_input_(now),
        options_seen_(!expects_input),
        input_open_(expects_input),
        on_expiry_(std::move(on_expiry)) {}
  // The limit passed at `now`, if any (requires mu_).
  std::optional<CallLimit> ExpiredLocked(absl::Time now, const CallLimits& limits) const;

  std::mutex mu_;
  std::condition_variable cv_;
  const absl::Time started_;
  absl::Time last_input_;
  bool options_seen_;
  bool input_open_;
  bool live_ = false;
  std::optional<absl::Time> write_since_;
  bool ended_ = false;
  std::optional<std::thread::id> firing_on_;  // the watchdog thread while it runs the callback
  std::function<void(CallLimit, absl::Status)> on_expiry_;
};

class CallWatchdog {
 public:
  explicit CallWatchdog(CallLimits limits);
  ~CallWatchdog();  // stops the thread (calls still watched get no callback)

  // Starts watching a call. `expects_input`: a Generate stream (options and input messages
  // follow); false for GenerateFromAudio (its request is the input). `on_expiry` gets the limit
  // and the status to end the call with.
  std::shared_ptr<WatchedCall> Watch(bool expects_input,
                                     std::function<void(CallLimit, absl::Status)> on_expiry);

  const CallLimits& limits() const { return limits_; }

 private:
  void Run();

  const CallLimits limits_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::vector<std::shared_ptr<WatchedCall>> calls_;
  std::thread thread_;
};

}  // namespace bailando::service
