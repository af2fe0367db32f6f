// Exit codes of bailando-client, so that scripts (and container health probes) can tell the
// outcomes apart. Local problems (arguments, files) use the project's codes 0-2
// (core/common/exit_codes.h); the server's statuses get 3-7. Documented in docs/service.md.
#pragma once

#include "absl/status/status.h"
#include "core/common/exit_codes.h"

namespace bailando::client {

inline constexpr int kExitOk = bailando::kExitOk;
// Runtime failure (server INTERNAL/UNKNOWN, output write); --health: not SERVING.
inline constexpr int kExitFailure = bailando::kExitFailure;
// Bad flags, or an unreadable / malformed local input file.
inline constexpr int kExitBadArguments = bailando::kExitBadInput;
// The server rejected the input or options (INVALID_ARGUMENT, OUT_OF_RANGE, FAILED_PRECONDITION).
inline constexpr int kExitRejected = 3;
// UNAVAILABLE: unreachable, still loading or draining (retry later).
inline constexpr int kExitUnavailable = 4;
inline constexpr int kExitOverloaded = 5;  // RESOURCE_EXHAUSTED: at capacity, retry later
inline constexpr int kExitDeadline = 6;    // DEADLINE_EXCEEDED (--deadline)
inline constexpr int kExitCancelled = 7;   // CANCELLED

// The exit code for a call's final status (the server's or the channel's).
int RemoteExitCode(const absl::Status& status);

}  // namespace bailando::client
