// The batching worker pool's settings (service/scheduling/scheduler.h), held once:
// ServerConfig::scheduler carries them, the server's flags and the load generator fill them,
// Validate checks the ranges.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"

namespace bailando::service {

struct SchedulerConfig {
  int max_batch = 8;
  // A step with fewer than max_batch ready streams waits this long (from when its oldest stream
  // became ready) for more, but only while other streams could become ready meanwhile.
  absl::Duration max_queue_delay = absl::Milliseconds(2);
  int model_threads = 1;
  // First-frame priority: while a stream that has not yet sent motion frames is ready, a worker's
  // step runs only such streams (oldest first, up to max_batch), topped up with the longest-waiting
  // other streams to this many; the others wait meanwhile (each still gets a turn in the top-up).
  // A newcomer's first frames (25 steps in exact mode, 1 in low-latency mode) then cost small
  // batched steps instead of full ones. 1 (the default) runs newcomers by themselves: a partner
  // adds its own cost to each of their steps, and 2 measured worse (docs/service.md). 0 = off:
  // every ready stream in turn, oldest first.
  int first_frame_batch = 1;
  // Express workers, besides the model_threads: each takes only streams before their first
  // frames (oldest first, up to max_batch, never waiting for a fuller batch) while every regular
  // worker is busy, and sleeps otherwise; its steps use one intra-op thread
  // (DanceModel::LimitCallingThreadIntraOpThreads). A
  // newcomer's first step then starts at once instead of after the batched step already running (up
  // to tens of milliseconds at 8 streams); the cores are shared meanwhile. 0 = none.
  int first_frame_workers = 1;
  // The regular workers (and the intra-op threads they start) raise their nice value by this
  // much, per thread (Linux): when every core is busy, the express workers, gRPC and featurizer
  // threads run first, and a newcomer's one step does not wait behind the batch, which takes the
  // cores back as soon as they are free. 0 = the same priority as the rest of the process.
  int worker_nice = 10;

  // INVALID_ARGUMENT naming the first setting out of its range ("server config: max_batch = 0 is
  // outside [1, 1024]").
  absl::Status Validate() const;
  std::string ToString() const;  // "name=value" lines, as ServerConfig::ToString prints them
};

}  // namespace bailando::service
