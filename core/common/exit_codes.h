// Process exit codes of the command-line programs (`bailando`, `bailando-server`,
// `bailando-client`) and the one mapping from a Status to them, so that scripts can tell a bad
// input from a failure whatever the sub-command. The table is in docs/architecture.md.
#pragma once

#include "absl/status/status.h"

namespace bailando {

inline constexpr int kExitOk = 0;
// A runtime failure: I/O (permissions, disk full), an internal error, an unavailable resource.
inline constexpr int kExitFailure = 1;
// Bad arguments or bad input data: unknown flags, invalid values, missing or malformed input
// files, inconsistent models.
inline constexpr int kExitBadInput = 2;

// OK -> 0; INVALID_ARGUMENT, NOT_FOUND, OUT_OF_RANGE, FAILED_PRECONDITION, ALREADY_EXISTS -> 2;
// everything else -> 1.
int ExitCodeFor(const absl::Status& status);

}  // namespace bailando
