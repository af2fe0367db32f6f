// SchedulerConfig validation and printing.
#include "service/scheduling/scheduler_config.h"

#include "absl/strings/str_cat.h"
#include "service/config/range_check.h"

namespace bailando::service {

absl::Status SchedulerConfig::Validate() const {
  if (absl::Status status = CheckRanges({
          {"max_batch", max_batch, 1, 1024},
          {"model_threads", model_threads, 1, 256},
          {"first_frame_batch", first_frame_batch, 0, 1024},
          {"first_frame_workers", first_frame_workers, 0, 256},
          {"worker_nice", worker_nice, 0, 19},  // Linux nice values end at 19
      });
      !status.ok()) {
    return status;
  }
  return CheckRanges(
      {{"max_queue_delay", max_queue_delay, absl::ZeroDuration(), absl::Seconds(10)}});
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
