// google.rpc.BadRequest <-> absl::Status payload <-> gRPC error details.
#include "proto/bad_request.h"

#include "absl/strings/cord.h"
#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"

namespace bailando::rpc {

absl::Status InvalidFieldError(absl::string_view field, absl::string_view message) {
  google::rpc::BadRequest request;
  google::rpc::BadRequest::FieldViolation* violation = request.add_field_violations();
  violation->set_field(std::string(field));
  violation->set_description(std::string(message));
  absl::Status status = absl::InvalidArgumentError(message);
  status.SetPayload(kBadRequestTypeUrl, absl::Cord(request.SerializeAsString()));
  return status;
}

std::vector<FieldViolation> FieldViolations(const absl::Status& status) {
  std::vector<FieldViolation> out;
  const absl::optional<absl::Cord> payload = status.GetPayload(kBadRequestTypeUrl);
  google::rpc::BadRequest request;
  if (!payload || !request.ParseFromString(std::string(*payload))) return out;
  for (const auto& v : request.field_violations()) out.push_back({v.field(), v.description()});
  return out;
}

std::string GrpcErrorDetails(const absl::Status& status) {
  const absl::optional<absl::Cord> payload = status.GetPayload(kBadRequestTypeUrl);
  if (!payload) return "";
  google::rpc::Status details;
  details.set_code(static_cast<int>(status.code()));
  details.set_message(std::string(status.message()));
  google::protobuf::Any* any = details.add_details();
  any->set_type_url(kBadRequestTypeUrl);
  any->set_value(std::string(*payload));
  return details.SerializeAsString();
}

absl::Status StatusFromGrpc(int code, absl::string_view message, absl::string_view details) {
  absl::Status status(static_cast<absl::StatusCode>(code), message);
  google::rpc::Status parsed;
  if (details.empty() || !parsed.ParseFromString(std::string(details))) return status;
  for (const google::protobuf::Any& any : parsed.details()) {
    if (any.type_url() == kBadRequestTypeUrl) {
      status.SetPayload(kBadRequestTypeUrl, absl::Cord(any.value()));
    }
  }
  return status;
}

}  // namespace bailando::rpc
