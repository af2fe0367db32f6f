// Exit codes of bailando-client, one per failure kind, so that scripts (and container health
// probes) can tell them apart. Documented in docs/service.md.
#pragma once

#include "absl/status/status.h"

namespace bailando::client {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure =
    1;  // runtime failure (server INTERNAL/UNKNOWN, output write); --health: not SERVING
inline constexpr int kExitBadArguments =
    2;  // bad flags, or an unreadable / malformed local input file
inline constexpr int kExitRejected =
    3;  // the server rejected the input or options (INVALID_ARGUMENT, OUT_OF_RANGE)
inline constexpr int kExitUnavailable =
    4;  // unreachable, draining (UNAVAILABLE) or still loading (FAILED_PRECONDITION)
inline constexpr int kExitOverloaded = 5;  // RESOURCE_EXHAUSTED: at capacity, retry later
inline constexpr int kExitDeadline = 6;    // DEADLINE_EXCEEDED (--deadline)
inline constexpr int kExitCancelled = 7;   // CANCELLED

// The exit code for a call's final status.
int ExitCodeFor(const absl::Status& status);

}  // namespace bailando::client
