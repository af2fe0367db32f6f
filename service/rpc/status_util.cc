// The one place where absl::Status becomes grpc::Status.
#include "service/rpc/status_util.h"

#include <string>

#include "proto/bad_request.h"

namespace bailando::service {

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  if (code <= static_cast<int>(grpc::StatusCode::OK) ||
      code > static_cast<int>(grpc::StatusCode::UNAUTHENTICATED)) {
    return grpc::Status(grpc::StatusCode::UNKNOWN, std::string(status.message()));
  }
  // A wrong field's google.rpc.BadRequest travels as the standard error details.
  return grpc::Status(static_cast<grpc::StatusCode>(code), std::string(status.message()),
                      rpc::GrpcErrorDetails(status));
}

}  // namespace bailando::service
