// A small FIFO thread pool for blocking work that must not run on gRPC threads (audio decoding
// and feature extraction). Jobs run in submission order on `threads` threads.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace bailando::service {

class WorkQueue {
 public:
  explicit WorkQueue(int threads);
  ~WorkQueue();  // runs the jobs already queued, then joins
  WorkQueue(const WorkQueue&) = delete;
  WorkQueue& operator=(const WorkQueue&) = delete;

  // Queues a job unless `max_pending` jobs already wait (then false: the caller rejects).
  bool TrySubmit(std::function<void()> job, size_t max_pending);
  // Queues a job unconditionally (for work already bounded by admission).
  void Submit(std::function<void()> job);
  size_t pending() const;

 private:
  void Run();

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace bailando::service
