// The service's named metrics (what /metrics shows); one instance per server.
#pragma once

#include <functional>

#include "service/metrics.h"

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
  CounterFamily& timeouts;    // label limit: options | idle | duration | write_stall
  Counter& frames_generated;  // dance frames handed to gRPC (60 fps)
  Counter& codes_generated;   // model steps (one code pair each)
  Histogram& batch_size;      // streams per batched model step
  Histogram& step_seconds;    // one batched DanceModel::Step
  Histogram& decode_seconds;  // one StreamingDecoder::Push
  Histogram& time_to_first_frame_seconds;
  Histogram& queue_wait_seconds;  // admission queue
  Histogram& featurize_seconds;   // audio decode + features
};

}  // namespace bailando::service
