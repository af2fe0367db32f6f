// The command-line flags of the batching worker pool (SchedulerConfig): --max_batch,
// --max_queue_delay, --model_threads, --first_frame_batch, --first_frame_workers, --worker_nice.
// Defined once, with SchedulerConfig's defaults, for bailando-server (which also reads them from
// BAILANDO_* environment variables, server_flags.h) and bailando-loadgen's in-process server.
#pragma once

#include "service/scheduling/scheduler_config.h"

namespace bailando::service {

// The current values of the flags above (not yet validated: SchedulerConfig::Validate).
SchedulerConfig SchedulerConfigFromFlags();

}  // namespace bailando::service
