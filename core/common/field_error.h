// Errors that name the input field they are about, structurally: the field travels as a status
// payload beside the message, so a caller (the service's google.rpc.BadRequest) reads the field
// without parsing the message. Header only: the plain-C++ validators (sampling.h, the live front
// end's ValidatePcmFormat) use it without linking bailando_common.
#pragma once

#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/cord.h"
#include "absl/strings/string_view.h"

namespace bailando {

// The payload's type URL (absl::Status payloads are keyed by one).
inline constexpr absl::string_view kErrorFieldPayload = "type.bailando/bailando.ErrorField";

// INVALID_ARGUMENT with `message`, about the field `field` (a path such as "top_p" or
// "pcm.channels", relative to what the validator was given).
inline absl::Status InvalidFieldArgument(absl::string_view field, absl::string_view message) {
  absl::Status status = absl::InvalidArgumentError(message);
  status.SetPayload(kErrorFieldPayload, absl::Cord(field));
  return status;
}

// The field an error names (InvalidFieldArgument), or nullopt when it names none.
inline std::optional<std::string> ErrorField(const absl::Status& status) {
  // absl::optional: Debian's abseil does not alias std::optional.
  const auto field = status.GetPayload(kErrorFieldPayload);
  if (!field.has_value()) return std::nullopt;
  return std::string(*field);
}

}  // namespace bailando
