// Continuous batching over DanceModel::Step.
#include "service/scheduling/scheduler.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <utility>

#include "absl/strings/str_cat.h"
#include "service/rpc/status_util.h"

namespace bailando::service {
namespace {

double Seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// Raises the calling thread's nice value by `increment` (Linux: nice is per thread, and threads
// it creates later inherit it). Best effort: raising nice needs no privilege, and a refusal only
// leaves the priority as it was.
void LowerCallingThreadPriority(int increment) {
  const id_t thread = static_cast<id_t>(gettid());
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, thread);
  if (errno != 0) return;
  setpriority(PRIO_PROCESS, thread, std::min(nice + increment, 19));
}

}  // namespace

Scheduler::Scheduler(SchedulerConfig config, Admission* admission, ServiceMetrics* metrics)
    : config_(config), admission_(admission), metrics_(metrics) {
  for (int i = 0; i < config_.model_threads; ++i) {
    workers_.emplace_back([this] { WorkerLoop(/*express=*/false); });
  }
  for (int i = 0; i < config_.first_frame_workers; ++i) {
    workers_.emplace_back([this] { WorkerLoop(/*express=*/true); });
  }
}

Scheduler::~Scheduler() { Stop(); }

absl::Status Scheduler::Submit(std::shared_ptr<StreamSession> session) {
  const uint64_t id = session->id();
  std::lock_guard<std::mutex> lock(mu_);
  if (stopping_) return absl::UnavailableError("server is stopping");
  // Admission under mu_: a worker's Release() (also under mu_) cannot hand this stream a slot
  // before its entry exists.
  Admission::Refusal refusal = Admission::Refusal::kNone;
  absl::StatusOr<Admission::Placement> placement =
      admission_->Admit(id, session->client(), &refusal);
  if (!placement.ok()) {
    if (metrics_ != nullptr) {
      metrics_->rejections.WithLabel(Admission::RefusalLabel(refusal)).Increment();
    }
    return placement.status();
  }
  if (metrics_ != nullptr) metrics_->streams_started.Increment();
  Entry& entry = entries_[id];
  entry.session = std::move(session);
  if (*placement == Admission::Placement::kActive) {
    entry.session->MarkActivated();
    EnqueueLocked(entry, Clock::now());
    cv_.notify_all();  // express workers wait for newcomers only: wake every worker
  } else {
    entry.state = State::kWaitingForSlot;
  }
  return absl::OkStatus();
}

void Scheduler::Notify(uint64_t stream_id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = entries_.find(stream_id);
  if (it == entries_.end()) return;
  Entry& entry = it->second;
  switch (entry.state) {
    case State::kWaitingForSlot:
      // Cancelled (or failed) before getting a slot: it leaves the queue now.
      if (entry.session->ended()) {
        admission_->Withdraw(stream_id);
        entries_.erase(it);
      }
      break;
    case State::kIdle:
      EnqueueLocked(entry, Clock::now());
      cv_.notify_all();  // express workers wait for newcomers only: wake every worker
      break;
    case State::kQueued:
      break;
    case State::kRunning:
      entry.notified_while_running = true;
      break;
  }
}

void Scheduler::EnqueueLocked(Entry& entry, Clock::time_point now) {
  entry.state = State::kQueued;
  entry.ready_since = now;
  entry.awaits_streamed_input = false;
  entry.paused = false;
  ready_.push_back(&entry);
}

int Scheduler::streams() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(entries_.size());
}

Scheduler::Stats Scheduler::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  Stats stats;
  for (const auto& [id, entry] : entries_) {
    switch (entry.state) {
      case State::kWaitingForSlot:
        ++stats.waiting_for_slot;
        break;
      case State::kIdle:
        ++stats.idle;
        stats.paused += entry.paused ? 1 : 0;
        break;
      case State::kQueued:
        ++stats.ready;
        break;
      case State::kRunning:
        ++stats.running;
        break;
    }
  }
  return stats;
}

bool Scheduler::ShouldWaitForFullerBatch(Clock::time_point now, Clock::time_point* until) const {
  if (config_.max_queue_delay <= absl::ZeroDuration()) return false;
  if (static_cast<int>(ready_.size()) >= config_.max_batch) return false;
  *until = ready_.front()->ready_since + std::chrono::duration_cast<Clock::duration>(
                                             absl::ToChronoNanoseconds(config_.max_queue_delay));
  if (now >= *until) return false;
  // Only worth waiting if some stream could become ready meanwhile: one being stepped by another
  // worker, or a feature stream waiting for its next frame. (Paused readers and audio streams
  // still uploading cannot.)
  for (const auto& [id, entry] : entries_) {
    if (entry.state == State::kRunning ||
        (entry.state == State::kIdle && entry.awaits_streamed_input)) {
      return true;
    }
  }
  return false;
}

bool Scheduler::NewcomerReadyLocked() const {
  return std::any_of(ready_.begin(), ready_.end(),
                     [](const Entry* e) { return !e->first_frames_sent; });
}

void Scheduler::WorkerLoop(bool express) {
  // An express worker's steps run beside the regular workers' batched steps: one intra-op
  // thread, so that they do not add a whole second team of threads spinning for the cores. (A
  // setting of the calling thread, made through its first stream's model.)
  bool intra_op_limited = false;
  if (!express && config_.worker_nice > 0) LowerCallingThreadPriority(config_.worker_nice);
  while (true) {
    std::vector<Entry*> claimed;
    std::vector<double> ready_waits;
    {
      std::unique_lock<std::mutex> lock(mu_);
      while (true) {
        if (stopping_) return;
        if (express) {
          // Only while every regular worker is busy: an idle one takes the newcomer itself
          // (first-frame priority), with all its intra-op threads.
          if (NewcomerReadyLocked() && idle_workers_ == 0) break;  // never waits for more
          cv_.wait(lock);
          continue;
        }
        if (ready_.empty()) {
          ++idle_workers_;
          cv_.wait(lock);
          --idle_workers_;
          continue;
        }
        Clock::time_point until;
        if (ShouldWaitForFullerBatch(Clock::now(), &until)) {
          cv_.wait_until(lock, until);
          continue;
        }
        break;
      }
      const Clock::time_point now = Clock::now();
      if (express) {
        ClaimNewcomersLocked(/*top_up=*/0, &claimed);
      } else {
        ClaimBatchLocked(&claimed);
        // This worker is busy now: a newcomer it left in the queue is the express worker's.
        if (config_.first_frame_workers > 0 && NewcomerReadyLocked()) cv_.notify_all();
      }
      for (Entry* entry : claimed) {
        entry->state = State::kRunning;
        entry->notified_while_running = false;
        ready_waits.push_back(Seconds(now - entry->ready_since));
      }
    }
    for (size_t i = 0; i < claimed.size(); ++i) claimed[i]->session->AddReadyWait(ready_waits[i]);
    if (express && !intra_op_limited && !claimed.empty()) {
      claimed.front()->session->model().LimitCallingThreadIntraOpThreads(1);
      intra_op_limited = true;
    }
    RunBatch(claimed);
  }
}

void Scheduler::ClaimNewcomersLocked(size_t top_up, std::vector<Entry*>* claimed) {
  // The streams still waiting for their first frames, oldest first; then the longest-waiting
  // others up to top_up. Everything else keeps its place in the queue.
  const size_t max_batch = static_cast<size_t>(config_.max_batch);
  top_up = std::min(top_up, max_batch);
  std::vector<bool> take(ready_.size(), false);
  for (size_t i = 0; i < ready_.size() && claimed->size() < max_batch; ++i) {
    if (ready_[i]->first_frames_sent) continue;
    take[i] = true;
    claimed->push_back(ready_[i]);
  }
  for (size_t i = 0; i < ready_.size() && claimed->size() < top_up; ++i) {
    if (take[i]) continue;
    take[i] = true;
    claimed->push_back(ready_[i]);
  }
  std::deque<Entry*> rest;
  for (size_t i = 0; i < ready_.size(); ++i) {
    if (!take[i]) rest.push_back(ready_[i]);
  }
  ready_.swap(rest);
}

void Scheduler::ClaimBatchLocked(std::vector<Entry*>* claimed) {
  const size_t max_batch = static_cast<size_t>(config_.max_batch);
  const bool priority = config_.first_frame_batch > 0 && NewcomerReadyLocked();
  if (!priority) {
    // At most this worker's share of the streams that are ready or being stepped, split evenly
    // over the regular workers: when a batched step costs about the sum of its streams (the
    // default window recomputes every stream's whole window), one worker taking every stream
    // would leave the other cores idle. With one worker, or more streams than
    // workers x max_batch, this is max_batch as before.
    size_t active = ready_.size();
    for (const auto& [id, entry] : entries_) active += entry.state == State::kRunning ? 1 : 0;
    const size_t workers = static_cast<size_t>(config_.model_threads);
    const size_t share = std::min(max_batch, (active + workers - 1) / workers);
    while (!ready_.empty() && claimed->size() < share) {
      claimed->push_back(ready_.front());
      ready_.pop_front();
    }
    return;
  }
  ClaimNewcomersLocked(static_cast<size_t>(config_.first_frame_batch), claimed);
}

void Scheduler::RunBatch(std::vector<Entry*>& claimed) {
  // Entries are only touched under mu_ below; the sessions are ours until then.
  std::vector<std::shared_ptr<StreamSession>> sessions;
  for (Entry* entry : claimed) sessions.push_back(entry->session);

  const absl::Time now = absl::Now();
  std::vector<StreamSession::Action> actions;
  std::vector<StreamSession*> to_step;
  for (const auto& session : sessions) {
    actions.push_back(session->Prepare(now));
    if (actions.back() == StreamSession::Action::kStep) to_step.push_back(session.get());
  }
  // Streams of one model version step together (a rollout has two versions running at once).
  while (!to_step.empty()) {
    const DanceModel* model = &to_step.front()->model();
    std::vector<StreamSession*> same_model, others;
    for (StreamSession* s : to_step) (&s->model() == model ? same_model : others).push_back(s);
    StepStreams(same_model);
    to_step.swap(others);
  }
  for (size_t i = 0; i < sessions.size(); ++i) {
    StreamSession& session = *sessions[i];
    const bool last_step_done = actions[i] == StreamSession::Action::kStep && !session.ended() &&
                                session.generation()->Finished();
    if (actions[i] == StreamSession::Action::kFinish || last_step_done) session.Finish();
  }

  std::vector<uint64_t> ended;  // their slots are free
  {
    std::lock_guard<std::mutex> lock(mu_);
    const Clock::time_point queued_at = Clock::now();
    for (size_t i = 0; i < claimed.size(); ++i) {
      Entry& entry = *claimed[i];
      StreamSession& session = *sessions[i];
      entry.first_frames_sent = entry.first_frames_sent || session.first_frames_sent();
      if (session.ended()) {
        entries_.erase(session.id());
        ended.push_back(session.id());
      } else if (entry.notified_while_running ||
                 (actions[i] != StreamSession::Action::kWaitOutput && session.Runnable())) {
        EnqueueLocked(entry, queued_at);
      } else {
        entry.state = State::kIdle;
        entry.paused = actions[i] == StreamSession::Action::kWaitOutput;
        entry.awaits_streamed_input = !entry.paused && session.AwaitsStreamedInput();
      }
    }
    for (uint64_t released : ended) {
      // Hand the slot to the queued stream whose turn it is (admission.h), if it is still held;
      // one that is gone passes the slot on.
      while (std::optional<uint64_t> next = admission_->Release(released)) {
        auto it = entries_.find(*next);
        released = *next;
        if (it == entries_.end() || it->second.state != State::kWaitingForSlot) continue;
        it->second.session->MarkActivated();
        EnqueueLocked(it->second, queued_at);
        break;
      }
    }
  }
  cv_.notify_all();
  for (const auto& session : sessions) session->NotifySink();
}

void Scheduler::StepStreams(const std::vector<StreamSession*>& streams) {
  const DanceModel& model = streams.front()->model();
  const auto run = [&model](absl::Span<GenerationSession* const> batch) -> absl::Status {
    return StatusFromExceptions("model step", [&] { return model.Step(batch); });
  };
  std::vector<GenerationSession*> batch;
  std::vector<int64_t> steps_before;
  for (StreamSession* s : streams) {
    batch.push_back(s->generation());
    steps_before.push_back(s->generation()->steps_done());
  }
  const Clock::time_point start = Clock::now();
  const absl::Status status = run(batch);
  const double seconds = Seconds(Clock::now() - start);
  if (metrics_ != nullptr) {
    metrics_->batch_size.Observe(static_cast<double>(batch.size()));
    metrics_->step_seconds.Observe(seconds);
  }
  const int batch_size = static_cast<int>(batch.size());
  if (status.ok()) {
    for (StreamSession* s : streams) s->AfterStep(batch_size, seconds);
    return;
  }
  // One stream's bad state must not fail the others: rerun the ones that did not advance alone.
  for (size_t i = 0; i < streams.size(); ++i) {
    StreamSession* s = streams[i];
    if (s->generation()->steps_done() > steps_before[i]) {
      s->AfterStep(batch_size, seconds);
      continue;
    }
    absl::Status alone = batch_size == 1 ? status : run(absl::MakeConstSpan(&batch[i], 1));
    if (alone.ok()) {
      s->AfterStep(1, seconds);
    } else {
      s->Fail(absl::Status(alone.code(), absl::StrCat("model step failed: ", alone.message())));
    }
  }
}

void Scheduler::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& worker : workers_) {
    if (worker.joinable()) worker.join();
  }
  std::vector<std::shared_ptr<StreamSession>> remaining;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [id, entry] : entries_) {
      if (entry.state == State::kWaitingForSlot) admission_->Withdraw(id);
    }
    for (auto& [id, entry] : entries_) {
      if (entry.state != State::kWaitingForSlot) admission_->Release(id);
      remaining.push_back(entry.session);
    }
    entries_.clear();
    ready_.clear();
  }
  for (const auto& session : remaining) {
    session->Fail(absl::UnavailableError("server stopped before the stream finished"));
    session->NotifySink();
  }
}

}  // namespace bailando::service
