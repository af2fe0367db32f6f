// Per-frame latency of a live (PCM) stream: the sender logs when each sample was handed to the
// transport, and a dance frame's latency is its arrival time minus the sending time of the sample
// at its music time (frame f belongs to the music f / 60 s after the first sample).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <utility>
#include <vector>

namespace bailando::client {

using LatencyClock = std::chrono::steady_clock;

// The sample (per channel, at `sample_rate_hz`) at the music time of dance frame `frame` (60 fps):
// floor(frame * rate / 60).
int64_t SampleOfDanceFrame(int64_t frame, int sample_rate_hz);

// When the samples of one live stream were sent, and the latency of the frames that come back.
// Thread-safe: the sender records, the reader asks.
class PcmSendLog {
 public:
  explicit PcmSendLog(int sample_rate_hz) : sample_rate_hz_(sample_rate_hz) {}

  // Samples [samples_sent(), end_sample) were handed to the transport at `when` (a sample counts as
  // sent with its last byte). Calls come in increasing `end_sample`; a call that adds no sample is
  // ignored.
  void RecordSent(int64_t end_sample, LatencyClock::time_point when);
  // The input is complete (half-close): frames whose music time lies after the last sample (the
  // end of the last music frame) count from the sending of the last sample.
  void MarkEnded();

  // Appends the latencies, in seconds, of dance frames [first_frame, first_frame + num_frames),
  // which arrived at `arrival`. Frames are asked for in increasing order across calls: the log
  // forgets the sends before the frame asked for, so that its memory stays bounded by the
  // samples between the dance and the sender, not by the stream's length.
  // A frame whose sample had not been sent when it arrived (a server running ahead of the music:
  // impossible for a causal server) gets latency 0 and is counted in frames_ahead_of_music().
  void AppendFrameLatencies(int64_t first_frame, int64_t num_frames,
                            LatencyClock::time_point arrival, std::vector<double>* latencies);

  int64_t samples_sent() const;
  int64_t frames_ahead_of_music() const;
  size_t retained_sends() const;  // sends still kept (those not yet older than the dance)
  int sample_rate_hz() const { return sample_rate_hz_; }

 private:
  const int sample_rate_hz_;
  mutable std::mutex mu_;
  std::deque<std::pair<int64_t, LatencyClock::time_point>> sends_;  // (end sample, when)
  int64_t samples_sent_ = 0;
  LatencyClock::time_point last_send_{};
  bool ended_ = false;
  int64_t ahead_ = 0;
};

// The q-quantile (q in [0, 1]) by linear interpolation between order statistics (numpy's
// default); 0 for no values.
double Percentile(std::vector<double> values, double q);

struct LatencyPercentiles {
  int64_t count = 0;
  double p50 = 0, p95 = 0, p99 = 0, max = 0;  // seconds
};
LatencyPercentiles SummarizeLatencies(std::vector<double> seconds);

}  // namespace bailando::client
