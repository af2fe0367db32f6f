// The one place where absl::Status becomes grpc::Status (docs/architecture.md, "Errors").
#pragma once

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace bailando::service {

// Same code (the two enums share google.rpc.Code's numbering), same message. Codes outside
// gRPC's range become UNKNOWN so that a corrupt status can never produce an invalid wire code.
grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace bailando::service
