// The one place where absl::Status becomes grpc::Status (docs/architecture.md, "Errors").
#pragma once

#include <grpcpp/support/status.h>

#include <exception>
#include <new>
#include <type_traits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace bailando::service {

// Same code (the two enums share google.rpc.Code's numbering), same message. Codes outside
// gRPC's range become UNKNOWN so that a corrupt status can never produce an invalid wire code.
grpc::Status ToGrpcStatus(const absl::Status& status);

// Runs `fn` (returning absl::Status or absl::StatusOr<T>) and turns anything it throws (a LibTorch
// error, std::bad_alloc, any exception) into INTERNAL naming `what`. The service's worker,
// featurizer and gRPC threads call the model and the front end only through it: an exception
// escaping a thread would end the process, and every other client's stream with it.
template <class Fn>
auto StatusFromExceptions(const char* what, Fn&& fn) -> std::invoke_result_t<Fn> {
  try {
    return fn();
  } catch (const std::bad_alloc&) {
    return absl::InternalError(absl::StrCat(what, ": out of memory"));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(what, " threw: ", e.what()));
  } catch (...) {
    return absl::InternalError(absl::StrCat(what, " threw a non-standard exception"));
  }
}

}  // namespace bailando::service
