// Per-frame latency of a live stream: the send log and the percentiles.
#include "client/live_latency.h"

#include <algorithm>

#include "core/common/constants.h"

namespace bailando::client {

int64_t SampleOfDanceFrame(int64_t frame, int sample_rate_hz) {
  return frame * sample_rate_hz / static_cast<int64_t>(kDanceFps);
}

void PcmSendLog::RecordSent(int64_t end_sample, LatencyClock::time_point when) {
  std::lock_guard<std::mutex> lock(mu_);
  if (end_sample <= samples_sent_) return;
  sends_.emplace_back(end_sample, when);
  samples_sent_ = end_sample;
  last_send_ = when;
}

void PcmSendLog::MarkEnded() {
  std::lock_guard<std::mutex> lock(mu_);
  ended_ = true;
}

void PcmSendLog::AppendFrameLatencies(int64_t first_frame, int64_t num_frames,
                                      LatencyClock::time_point arrival,
                                      std::vector<double>* latencies) {
  std::lock_guard<std::mutex> lock(mu_);
  for (int64_t f = first_frame; f < first_frame + num_frames; ++f) {
    const int64_t sample = SampleOfDanceFrame(f, sample_rate_hz_);
    // Sends that ended at or before this sample carried earlier samples only: later frames
    // need them no more.
    while (!sends_.empty() && sends_.front().first <= sample) sends_.pop_front();
    LatencyClock::time_point sent;
    if (!sends_.empty()) {
      sent = sends_.front().second;
    } else if (ended_ && samples_sent_ > 0) {
      sent = last_send_;  // after the last sample: the end of the input made this frame
    } else {
      ++ahead_;
      latencies->push_back(0);
      continue;
    }
    const double seconds = std::chrono::duration<double>(arrival - sent).count();
    if (seconds < 0) ++ahead_;
    latencies->push_back(std::max(0.0, seconds));
  }
}

int64_t PcmSendLog::samples_sent() const {
  std::lock_guard<std::mutex> lock(mu_);
  return samples_sent_;
}

int64_t PcmSendLog::frames_ahead_of_music() const {
  std::lock_guard<std::mutex> lock(mu_);
  return ahead_;
}

size_t PcmSendLog::retained_sends() const {
  std::lock_guard<std::mutex> lock(mu_);
  return sends_.size();
}

namespace {

double PercentileOfSorted(const std::vector<double>& values, double q) {
  if (values.empty()) return 0;
  const double rank = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(rank);
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (values[hi] - values[lo]) * (rank - static_cast<double>(lo));
}

}  // namespace

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return PercentileOfSorted(values, q);
}

LatencyPercentiles SummarizeLatencies(std::vector<double> seconds) {
  LatencyPercentiles p;
  p.count = static_cast<int64_t>(seconds.size());
  if (seconds.empty()) return p;
  std::sort(seconds.begin(), seconds.end());
  p.p50 = PercentileOfSorted(seconds, 0.50);
  p.p95 = PercentileOfSorted(seconds, 0.95);
  p.p99 = PercentileOfSorted(seconds, 0.99);
  p.max = seconds.back();
  return p;
}

}  // namespace bailando::client
