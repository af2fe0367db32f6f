// The HTTP gateway's JSON: protobuf's JSON mapping of the API's messages and the error object,
// shared by the HTTP routes (service/http/http_gateway.cc) and the live WebSocket
// (service/http/live_socket.cc), so that both speak exactly the same JSON.
#pragma once

#include <string>

#include <google/protobuf/message.h>
#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"

namespace bailando::service {

// "INVALID_ARGUMENT", "UNAUTHENTICATED", ... (absl's names, which are gRPC's).
std::string StatusCodeName(grpc::StatusCode code);

// {"error": {"code": "INVALID_ARGUMENT", "message": "..."}}; invalid UTF-8 in the message (it may
// quote the caller's bytes) is replaced, not thrown on.
std::string ErrorJson(grpc::StatusCode code, const std::string& message);

// Protobuf's JSON mapping on one line: lowerCamelCase names, int64 as strings, defaults omitted.
std::string ToJson(const google::protobuf::Message& message);

// Parses `json` into `message`; an unknown field is an error (a misspelt option is not silently
// a default). INVALID_ARGUMENT "<what>: <the parser's reason>".
absl::Status FromJson(const std::string& json, google::protobuf::Message* message,
                      const std::string& what);

// The HTTP status of a gRPC status code: INVALID_ARGUMENT / FAILED_PRECONDITION / OUT_OF_RANGE
// 400, UNAUTHENTICATED 401, PERMISSION_DENIED 403, NOT_FOUND 404, RESOURCE_EXHAUSTED 429,
// CANCELLED 499, UNIMPLEMENTED 501, UNAVAILABLE 503, DEADLINE_EXCEEDED 504, others 500.
int HttpStatusFor(grpc::StatusCode code);

}  // namespace bailando::service
