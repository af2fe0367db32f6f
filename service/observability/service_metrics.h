// The service's named metrics (what /metrics shows); one instance per server.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>

#include "service/observability/metrics.h"

namespace bailando::service {

struct ServiceMetrics {
  ServiceMetrics();

  // Gauges are read at scrape time from whoever owns the state.
  void SetStreamGauges(std::function<double()> active, std::function<double()> queued);
  void SetServingGauge(std::function<double()> serving);

  MetricsRegistry registry;

  Counter& streams_started;
  CounterFamily& streams_finished;  // label result: ok | invalid_argument | cancelled |
                                    // deadline_exceeded | error
  CounterFamily& rejections;  // label reason: queue_full | draining | not_ready | invalid_argument
  Counter& cancellations;     // client cancelled or disconnected mid-stream
  CounterFamily& timeouts;    // label limit: options | idle | duration | live_duration |
                              // write_stall
  Counter& frames_generated;  // dance frames handed to gRPC (60 fps)
  Counter& codes_generated;   // model steps (one code pair each)
  Histogram& batch_size;      // streams per batched model step
  Histogram& step_seconds;    // one batched DanceModel::Step
  Histogram& decode_seconds;  // one StreamingDecoder::Push
  Histogram& time_to_first_frame_seconds;
  Histogram& queue_wait_seconds;  // admission queue
  Histogram& featurize_seconds;   // audio decode + features (a live stream: its total)
  // Live (PCM) streams: the front end's fixed delay of each (seconds of music), and per motion
  // chunk the time from the arrival of the sample at its first frame's music time to the chunk
  // being queued for sending (seconds, server side).
  Histogram& live_feature_delay_seconds;
  Histogram& live_frame_latency_seconds;
  // Live streams admitted and not ended (bailando_live_streams), kept by StreamSession.
  std::atomic<int64_t> live_streams{0};
};

}  // namespace bailando::service
