// Flag definitions of SchedulerConfig (see scheduler_flags.h).
#include "service/config/scheduler_flags.h"

#include "absl/flags/flag.h"
#include "absl/time/time.h"

namespace {
const bailando::service::SchedulerConfig kDefaults;
}  // namespace

ABSL_FLAG(int, max_batch, kDefaults.max_batch, "Streams per batched model step");
ABSL_FLAG(absl::Duration, max_queue_delay, kDefaults.max_queue_delay,
          "How long a step may wait for a fuller batch (e.g. 2ms; 0 = never)");
ABSL_FLAG(int, model_threads, kDefaults.model_threads, "Worker threads running batched steps");
ABSL_FLAG(int, first_frame_batch, kDefaults.first_frame_batch,
          "Streams before their first frames step first, in batches topped up to this many "
          "(0 = off)");
ABSL_FLAG(int, first_frame_workers, kDefaults.first_frame_workers,
          "Extra workers that step only streams before their first frames, so that a newcomer "
          "does not wait for the running batch (0 = none)");
ABSL_FLAG(int, worker_nice, kDefaults.worker_nice,
          "Nice increment of the batching workers' threads, so that express workers, gRPC and "
          "featurizer threads get a busy machine's cores first (0 = none)");

namespace bailando::service {

SchedulerConfig SchedulerConfigFromFlags() {
  SchedulerConfig config;
  config.max_batch = absl::GetFlag(FLAGS_max_batch);
  config.max_queue_delay = absl::GetFlag(FLAGS_max_queue_delay);
  config.model_threads = absl::GetFlag(FLAGS_model_threads);
  config.first_frame_batch = absl::GetFlag(FLAGS_first_frame_batch);
  config.first_frame_workers = absl::GetFlag(FLAGS_first_frame_workers);
  config.worker_nice = absl::GetFlag(FLAGS_worker_nice);
  return config;
}

}  // namespace bailando::service
