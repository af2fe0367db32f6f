// The one Status -> exit code mapping (docs/architecture.md, "Exit codes").
#include "core/common/exit_codes.h"

#include "gtest/gtest.h"

namespace bailando {
namespace {

TEST(ExitCodesTest, BadInputIsTwoAndFailuresOne) {
  EXPECT_EQ(ExitCodeFor(absl::OkStatus()), kExitOk);
  for (const absl::Status& s :
       {absl::InvalidArgumentError(""), absl::NotFoundError(""), absl::OutOfRangeError(""),
        absl::FailedPreconditionError(""), absl::AlreadyExistsError("")}) {
    EXPECT_EQ(ExitCodeFor(s), kExitBadInput) << s;
  }
  for (const absl::Status& s :
       {absl::InternalError(""), absl::DataLossError(""), absl::PermissionDeniedError(""),
        absl::ResourceExhaustedError(""), absl::UnavailableError(""), absl::UnknownError("")}) {
    EXPECT_EQ(ExitCodeFor(s), kExitFailure) << s;
  }
}

}  // namespace
}  // namespace bailando
