// INVALID_ARGUMENT with the wrong field named in machine-readable form: a google.rpc.BadRequest,
// carried in absl::Status as a payload and on the wire as gRPC's error details (a serialized
// google.rpc.Status, the grpc-status-details-bin trailer), so that any gRPC client can read it.
// Shared by the service (which sets it) and the client library (which reads it back).
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace bailando::rpc {

// The absl::Status payload key: the Any type URL of google.rpc.BadRequest.
inline constexpr char kBadRequestTypeUrl[] = "type.googleapis.com/google.rpc.BadRequest";

struct FieldViolation {
  std::string field;        // the request field's path, e.g. "options.shift"
  std::string description;  // what is wrong with it
};

// INVALID_ARGUMENT whose message is `message` (which names the field, as every message of the
// service does) and whose BadRequest holds one violation of `field` described by `message`.
absl::Status InvalidFieldError(absl::string_view field, absl::string_view message);

// The violations a status carries; empty when it has none.
std::vector<FieldViolation> FieldViolations(const absl::Status& status);

// gRPC error details for `status`: a serialized google.rpc.Status holding its BadRequest, or ""
// when it carries none.
std::string GrpcErrorDetails(const absl::Status& status);

// A status from a gRPC code, message and error details; a BadRequest in the details comes back as
// the payload FieldViolations reads.
absl::Status StatusFromGrpc(int code, absl::string_view message, absl::string_view details);

}  // namespace bailando::rpc
