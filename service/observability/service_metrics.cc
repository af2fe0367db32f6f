// Registration of the service's metrics.
#include "service/observability/service_metrics.h"

namespace bailando::service {

ServiceMetrics::ServiceMetrics()
    : streams_started(
          registry.AddCounter("bailando_streams_started_total", "Generation streams admitted.")),
      streams_finished(registry.AddCounterFamily("bailando_streams_finished_total",
                                                 "Generation streams ended, by result.", "result")),
      rejections(registry.AddCounterFamily(
          "bailando_rejections_total", "Requests refused before generating, by reason.", "reason")),
      cancellations(registry.AddCounter("bailando_cancellations_total",
                                        "Streams cancelled or disconnected by the client.")),
      timeouts(registry.AddCounterFamily(
          "bailando_timeouts_total",
          "Calls ended by a server time limit (options_timeout, idle_timeout, "
          "max_stream_duration, max_live_duration, write_stall_timeout), by limit.",
          "limit")),
      frames_generated(registry.AddCounter("bailando_frames_generated_total",
                                           "Dance frames (60 fps) sent to clients.")),
      codes_generated(registry.AddCounter("bailando_codes_generated_total",
                                          "Code pairs generated (one per stream per step).")),
      batch_size(registry.AddHistogram("bailando_batch_size", "Streams per batched model step.",
                                       {1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64})),
      step_seconds(registry.AddHistogram("bailando_step_seconds",
                                         "Wall time of one batched model step.",
                                         ExponentialBuckets(0.0005, 2, 14))),
      decode_seconds(registry.AddHistogram("bailando_decode_seconds",
                                           "Wall time of one streaming-decoder push.",
                                           ExponentialBuckets(0.0001, 2, 14))),
      time_to_first_frame_seconds(
          registry.AddHistogram("bailando_time_to_first_frame_seconds",
                                "Options received to first motion chunk handed to gRPC.",
                                ExponentialBuckets(0.001, 2, 16))),
      queue_wait_seconds(registry.AddHistogram("bailando_queue_wait_seconds",
                                               "Time a stream waited for an active slot.",
                                               ExponentialBuckets(0.001, 2, 16))),
      featurize_seconds(registry.AddHistogram(
          "bailando_featurize_seconds",
          "Audio decode + feature extraction time (a live stream's: its total).",
          ExponentialBuckets(0.01, 2, 12))),
      live_feature_delay_seconds(registry.AddHistogram(
          "bailando_live_feature_delay_seconds",
          "The live front end's fixed delay (seconds of music), one observation per live stream.",
          {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.75, 1})),
      // 10 ms .. 22 s: low-latency mode's fraction of a second up to exact mode's lookahead
      // (3.3 s of music) on a loaded server.
      live_frame_latency_seconds(registry.AddHistogram(
          "bailando_live_frame_latency_seconds",
          "Live streams, per motion chunk: arrival of the sample at its first frame's music time "
          "to the chunk queued for sending.",
          ExponentialBuckets(0.01, 1.5, 20))) {
  registry.AddGauge("bailando_live_streams", "Live (PCM) streams admitted and not ended.",
                    [this] { return static_cast<double>(live_streams.load()); });
}

void ServiceMetrics::SetStreamGauges(std::function<double()> active,
                                     std::function<double()> queued) {
  registry.AddGauge("bailando_active_streams", "Streams holding an active slot.",
                    std::move(active));
  registry.AddGauge("bailando_queued_streams", "Streams waiting for an active slot.",
                    std::move(queued));
}

void ServiceMetrics::SetServingGauge(std::function<double()> serving) {
  registry.AddGauge("bailando_serving",
                    "1 when the model is loaded and the server is not draining.",
                    std::move(serving));
}

}  // namespace bailando::service
