// Test helper: an OutputSink that takes a StreamSession's output the way a reactor would (or
// holds it back, to play a slow reader) and records every message and the final status.
#pragma once

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <vector>

#include "absl/status/status.h"
#include "bailando/v1/dance.pb.h"
#include "core/generation/dance_model.h"
#include "service/scheduling/scheduler.h"
#include "service/scheduling/session.h"

namespace bailando::testing {

class StreamCollector : public service::OutputSink {
 public:
  StreamCollector(std::shared_ptr<service::StreamSession> session, service::Scheduler* scheduler,
                  bool reading = true)
      : session_(std::move(session)), scheduler_(scheduler), reading_(reading) {
    session_->AttachSink(this);
  }
  ~StreamCollector() override { session_->DetachSink(); }

  void OnOutputReady() override {
    std::lock_guard<std::mutex> lock(mu_);
    DrainLocked();
  }
  void SetReading(bool reading) {
    std::lock_guard<std::mutex> lock(mu_);
    reading_ = reading;
    DrainLocked();
  }
  bool WaitDone(std::chrono::milliseconds timeout = std::chrono::milliseconds(20000)) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return done_; });
  }
  // Waits until at least `n` motion chunks arrived (or the stream ended).
  bool WaitForChunks(size_t n,
                     std::chrono::milliseconds timeout = std::chrono::milliseconds(20000)) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return done_ || motion_chunks() >= n; });
  }

  bool done() {
    std::lock_guard<std::mutex> lock(mu_);
    return done_;
  }
  absl::Status status() {
    std::lock_guard<std::mutex> lock(mu_);
    return status_;
  }
  std::vector<v1::GenerateResponse> messages() {
    std::lock_guard<std::mutex> lock(mu_);
    return messages_;
  }
  size_t chunks() {
    std::lock_guard<std::mutex> lock(mu_);
    return motion_chunks();
  }
  // Concatenated codes / joints of the motion chunks.
  DanceCodes codes() {
    std::lock_guard<std::mutex> lock(mu_);
    DanceCodes codes;
    for (const auto& m : messages_) {
      if (!m.has_motion()) continue;
      codes.up.insert(codes.up.end(), m.motion().codes_up().begin(), m.motion().codes_up().end());
      codes.down.insert(codes.down.end(), m.motion().codes_down().begin(),
                        m.motion().codes_down().end());
    }
    return codes;
  }
  std::vector<float> joints() {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<float> joints;
    for (const auto& m : messages_) {
      if (m.has_motion())
        joints.insert(joints.end(), m.motion().joints().begin(), m.motion().joints().end());
    }
    return joints;
  }

 private:
  size_t motion_chunks() const {
    size_t n = 0;
    for (const auto& m : messages_) n += m.has_motion() ? 1 : 0;
    return n;
  }
  void DrainLocked() {
    while (reading_ && !done_) {
      v1::GenerateResponse message;
      absl::Status final_status;
      bool resume = false;
      const auto kind = session_->TakeOutput(&message, &final_status, &resume);
      if (resume) scheduler_->Notify(session_->id());
      if (kind == service::StreamSession::Output::kNone) break;
      if (kind == service::StreamSession::Output::kFinish) {
        done_ = true;
        status_ = final_status;
      } else {
        messages_.push_back(std::move(message));
      }
    }
    cv_.notify_all();
  }

  std::shared_ptr<service::StreamSession> session_;
  service::Scheduler* scheduler_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool reading_;
  bool done_ = false;
  absl::Status status_;
  std::vector<v1::GenerateResponse> messages_;
};

}  // namespace bailando::testing
