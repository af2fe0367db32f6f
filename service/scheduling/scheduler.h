// The batching worker pool (continuous batching): `model_threads` workers each take up to
// `max_batch` streams that have a step ready (oldest first, one step per stream; at most an even
// share of the streams ready or running, so that several workers all get some), run one
// batched DanceModel::Step without holding any lock, decode the new codes into each stream's
// outbox, and put the streams back at the end of the queue. Streams join and leave between steps.
// Streams that have not yet sent their first motion frames go first, in small batches (see
// SchedulerConfig::first_frame_batch), so a new stream's time to first frame does not grow with
// the number of streams already running; `first_frame_workers` extra workers take only such
// streams, so a newcomer does not wait for the batch already running.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "core/generation/dance_model.h"
#include "service/observability/service_metrics.h"
#include "service/scheduling/admission.h"
#include "service/scheduling/scheduler_config.h"
#include "service/scheduling/session.h"

namespace bailando::service {

class Scheduler {
 public:
  // `metrics` may be null. `admission` must outlive the scheduler. Each stream is stepped with its
  // own model (StreamSession::model()): one scheduler serves every model version, a batch's
  // streams of different versions take one DanceModel::Step per version.
  Scheduler(SchedulerConfig config, Admission* admission, ServiceMetrics* metrics);
  ~Scheduler();  // Stop()
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  // Admits the stream (active now or queued for a slot) and keeps it until it ends.
  // RESOURCE_EXHAUSTED / UNAVAILABLE from admission.
  absl::Status Submit(std::shared_ptr<StreamSession> session);
  // Something changed for the stream (input arrived, output drained, it failed or was
  // cancelled): it is looked at again by a worker. Never blocks beyond a short lock.
  void Notify(uint64_t stream_id);
  // Stops the workers after their current step; streams still held end with UNAVAILABLE.
  void Stop();

  int streams() const;  // held streams (active + queued)

  // Where the held streams are right now (for metrics and tests).
  struct Stats {
    int waiting_for_slot = 0;  // queued by admission
    int idle = 0;              // waiting for input, or paused by a full outbox
    int paused = 0;            // of the idle: outbox full
    int ready = 0;             // a step is (probably) ready: waiting for a batch
    int running = 0;           // being stepped
  };
  Stats stats() const;

 private:
  using Clock = std::chrono::steady_clock;
  enum class State { kWaitingForSlot, kIdle, kQueued, kRunning };
  struct Entry {
    std::shared_ptr<StreamSession> session;
    State state = State::kIdle;
    bool notified_while_running = false;
    bool awaits_streamed_input = false;  // idle, but a feature frame may arrive any moment
    bool paused = false;                 // idle because the outbox is full
    bool first_frames_sent = false;      // some motion frames are in its outbox (or sent)
    Clock::time_point ready_since{};
  };

  // A worker; `express`: takes only streams before their first frames (first_frame_workers).
  void WorkerLoop(bool express);
  // With mu_ held: whether a ready stream has not yet sent its first frames.
  bool NewcomerReadyLocked() const;
  // With mu_ held: whether the oldest ready stream should wait for a fuller batch, and until when.
  bool ShouldWaitForFullerBatch(Clock::time_point now, Clock::time_point* until) const;
  void EnqueueLocked(Entry& entry, Clock::time_point now);
  // With mu_ held: moves the next batch's entries from ready_ into `claimed`.
  void ClaimBatchLocked(std::vector<Entry*>* claimed);
  // With mu_ held: moves the ready newcomers (oldest first, up to max_batch), then the
  // longest-waiting other streams up to `top_up` in all, into `claimed`.
  void ClaimNewcomersLocked(size_t top_up, std::vector<Entry*>* claimed);
  void RunBatch(std::vector<Entry*>& claimed);
  // One batched Step of streams that share a model.
  void StepStreams(const std::vector<StreamSession*>& streams);

  const SchedulerConfig config_;
  Admission* const admission_;
  ServiceMetrics* const metrics_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::unordered_map<uint64_t, Entry> entries_;  // node-based: Entry addresses are stable
  std::deque<Entry*> ready_;
  bool stopping_ = false;
  // Regular workers waiting on an empty queue (an express worker defers to them; one waiting for
  // a fuller batch has work, and counts as busy).
  int idle_workers_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace bailando::service
