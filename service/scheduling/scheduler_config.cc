// SchedulerConfig validation and printing.
#include "service/scheduling/scheduler_config.h"

#include <cstdint>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace bailando::service {

absl::Status SchedulerConfig::Validate() const {
  struct IntRange {
    const char* name;
    int64_t value, lo, hi;
  };
  const IntRange ranges[] = {
      {"max_batch", max_batch, 1, 1024},
      {"model_threads", model_threads, 1, 256},
      {"first_frame_batch", first_frame_batch, 0, 1024},
      {"first_frame_workers", first_frame_workers, 0, 256},
      {"worker_nice", worker_nice, 0, 19},  // Linux nice values end at 19
  };
  for (const IntRange& r : ranges) {
    if (r.value < r.lo || r.value > r.hi) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "server config: %s = %d is outside [%d, %d]", r.name, r.value, r.lo, r.hi));
    }
  }
  if (max_queue_delay < absl::ZeroDuration() || max_queue_delay > absl::Seconds(10)) {
    return absl::InvalidArgumentError(
        absl::StrCat("server config: max_queue_delay = ", absl::FormatDuration(max_queue_delay),
                     " is outside [0, 10s]"));
  }
  return absl::OkStatus();
}

std::string SchedulerConfig::ToString() const {
  return absl::StrCat(                                                  //
      "max_batch=", max_batch, "\n",                                    //
      "max_queue_delay=", absl::FormatDuration(max_queue_delay), "\n",  //
      "model_threads=", model_threads, "\n",                            //
      "first_frame_batch=", first_frame_batch, "\n",                    //
      "first_frame_workers=", first_frame_workers, "\n",                //
      "worker_nice=", worker_nice, "\n");
}

}  // namespace bailando::service
