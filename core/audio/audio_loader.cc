// Decode on this thread, resample on a worker (see header).
#include "core/audio/audio_loader.h"

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <system_error>
#include <thread>

#include "core/audio/audio_decoder.h"
#include "core/audio/resampler.h"
#include "core/common/status_macros.h"

namespace bailando::audio {
namespace {

// Decoded blocks in flight between the threads (16384 samples each: ~1 MB in all).
constexpr size_t kMaxQueuedBlocks = 16;

// A DecodeSink that feeds an EssentiaResampler running on its own thread.
class ResamplingSink : public DecodeSink {
 public:
  explicit ResamplingSink(double target_rate) : target_rate_(target_rate) {}

  ~ResamplingSink() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    changed_.notify_all();
    if (worker_.joinable()) worker_.join();
  }

  absl::Status Begin(double sample_rate, int channels, int64_t frames_hint) override {
    result_.source_rate = sample_rate;
    result_.source_channels = channels;
    ASSIGN_OR_RETURN(resampler_, EssentiaResampler::Create(sample_rate, target_rate_));
    resampler_->ReserveOutput(frames_hint);
    try {
      worker_ = std::thread([this] { Work(); });
    } catch (const std::system_error&) {
      // No thread available: resample inline in Block().
    }
    return absl::OkStatus();
  }

  absl::Status Block(absl::Span<const float> mono) override {
    result_.source_frames += static_cast<int64_t>(mono.size());
    if (!worker_.joinable()) return resampler_->Push(mono);
    std::unique_lock<std::mutex> lock(mu_);
    changed_.wait(lock, [&] { return queue_.size() < kMaxQueuedBlocks || !worker_status_.ok(); });
    if (!worker_status_.ok()) return worker_status_;
    queue_.emplace_back(mono.begin(), mono.end());
    lock.unlock();
    changed_.notify_all();
    return absl::OkStatus();
  }

  // After a successful decode: drains the queue, flushes the resampler, returns everything.
  absl::StatusOr<LoadedAudio> Finish() {
    if (worker_.joinable()) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        input_done_ = true;
      }
      changed_.notify_all();
      worker_.join();
      RETURN_IF_ERROR(worker_status_);
    }
    ASSIGN_OR_RETURN(result_.signal, resampler_->Finish());
    return std::move(result_);
  }

 private:
  void Work() {
    while (true) {
      std::vector<float> block;
      {
        std::unique_lock<std::mutex> lock(mu_);
        changed_.wait(lock, [&] { return !queue_.empty() || input_done_ || stop_; });
        if (stop_ || queue_.empty()) return;  // stopped, or all input consumed
        block = std::move(queue_.front());
        queue_.pop_front();
      }
      changed_.notify_all();  // room for the decoder
      absl::Status st = resampler_->Push(block);
      if (!st.ok()) {
        std::lock_guard<std::mutex> lock(mu_);
        worker_status_ = std::move(st);
        changed_.notify_all();
        return;
      }
    }
  }

  const double target_rate_;
  std::unique_ptr<EssentiaResampler> resampler_;
  LoadedAudio result_;
  std::thread worker_;
  std::mutex mu_;
  std::condition_variable changed_;
  std::deque<std::vector<float>> queue_;  // guarded by mu_
  bool input_done_ = false;               // guarded by mu_
  bool stop_ = false;                     // guarded by mu_
  absl::Status worker_status_;            // guarded by mu_ (read by Finish after join)
};

// Forwards the decoded blocks to one ResamplingSink per rate.
class FanOutSink : public DecodeSink {
 public:
  explicit FanOutSink(absl::Span<const double> rates) {
    for (double rate : rates) sinks_.push_back(std::make_unique<ResamplingSink>(rate));
  }
  absl::Status Begin(double sample_rate, int channels, int64_t frames_hint) override {
    for (auto& sink : sinks_) RETURN_IF_ERROR(sink->Begin(sample_rate, channels, frames_hint));
    return absl::OkStatus();
  }
  absl::Status Block(absl::Span<const float> mono) override {
    for (auto& sink : sinks_) RETURN_IF_ERROR(sink->Block(mono));
    return absl::OkStatus();
  }
  absl::StatusOr<std::vector<LoadedAudio>> Finish() {
    std::vector<LoadedAudio> out;
    for (auto& sink : sinks_) {
      ASSIGN_OR_RETURN(LoadedAudio loaded, sink->Finish());
      out.push_back(std::move(loaded));
    }
    return out;
  }

 private:
  std::vector<std::unique_ptr<ResamplingSink>> sinks_;
};

}  // namespace

absl::StatusOr<std::vector<LoadedAudio>> LoadMonoFileAtRates(const std::string& path,
                                                             absl::Span<const double> rates,
                                                             const AudioLimits& limits) {
  FanOutSink sink(rates);
  RETURN_IF_ERROR(DecodeAudioFileTo(path, limits, &sink));
  return sink.Finish();
}

absl::StatusOr<std::vector<LoadedAudio>> LoadMonoBytesAtRates(absl::Span<const uint8_t> bytes,
                                                              absl::Span<const double> rates,
                                                              const AudioLimits& limits) {
  FanOutSink sink(rates);
  RETURN_IF_ERROR(DecodeAudioBytesTo(bytes, limits, &sink));
  return sink.Finish();
}

absl::StatusOr<LoadedAudio> LoadMonoFile(const std::string& path, double sample_rate,
                                         const AudioLimits& limits) {
  ResamplingSink sink(sample_rate);
  RETURN_IF_ERROR(DecodeAudioFileTo(path, limits, &sink));
  return sink.Finish();
}

absl::StatusOr<LoadedAudio> LoadMonoBytes(absl::Span<const uint8_t> bytes, double sample_rate,
                                          const AudioLimits& limits) {
  ResamplingSink sink(sample_rate);
  RETURN_IF_ERROR(DecodeAudioBytesTo(bytes, limits, &sink));
  return sink.Finish();
}

}  // namespace bailando::audio
