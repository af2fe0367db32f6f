// The range check of every configuration setting (ServerConfig, SchedulerConfig): one table form,
// one message ("server config: max_batch = 0 is outside [1, 1024]").
#pragma once

#include <cstdint>
#include <initializer_list>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/time.h"

namespace bailando::service {

// A setting's name, its value and the inclusive range it must lie in.
struct IntRange {
  const char* name;
  int64_t value, lo, hi;
};
struct DurationRange {
  const char* name;
  absl::Duration value, lo, hi;
};

// INVALID_ARGUMENT naming the first setting outside its range, else OK.
inline absl::Status CheckRanges(std::initializer_list<IntRange> ranges) {
  for (const IntRange& r : ranges) {
    if (r.value < r.lo || r.value > r.hi) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "server config: %s = %d is outside [%d, %d]", r.name, r.value, r.lo, r.hi));
    }
  }
  return absl::OkStatus();
}
inline absl::Status CheckRanges(std::initializer_list<DurationRange> ranges) {
  for (const DurationRange& r : ranges) {
    if (r.value < r.lo || r.value > r.hi) {
      return absl::InvalidArgumentError(absl::StrCat(
          "server config: ", r.name, " = ", absl::FormatDuration(r.value), " is outside [",
          absl::FormatDuration(r.lo), ", ", absl::FormatDuration(r.hi), "]"));
    }
  }
  return absl::OkStatus();
}

}  // namespace bailando::service
