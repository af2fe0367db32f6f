// GoogleTest matchers for absl::Status and absl::StatusOr, after abseil's own (not in Debian's
// absl 20220623):
//   EXPECT_THAT(status, IsOk());
//   EXPECT_THAT(result, StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("shape")));
//   ASSERT_OK_AND_ASSIGN(NpyArray a, ReadNpy(path));
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace bailando::testing {

inline const absl::Status& GetStatus(const absl::Status& status) { return status; }
template <typename T>
const absl::Status& GetStatus(const absl::StatusOr<T>& status_or) {
  return status_or.status();
}

MATCHER(IsOk, negation ? "is not OK" : "is OK") {
  const absl::Status& status = GetStatus(arg);
  if (!status.ok()) *result_listener << "the status is " << status;
  return status.ok();
}

MATCHER_P(StatusIs, code, "has status code " + ::testing::PrintToString(code)) {
  const absl::Status& status = GetStatus(arg);
  *result_listener << "the status is " << status;
  return status.code() == code;
}

MATCHER_P2(StatusIs, code, message_matcher,
           "has status code " + ::testing::PrintToString(code) + " and a message that " +
               ::testing::DescribeMatcher<std::string>(message_matcher)) {
  const absl::Status& status = GetStatus(arg);
  *result_listener << "the status is " << status;
  return status.code() == code &&
         ::testing::ExplainMatchResult(message_matcher, std::string(status.message()),
                                       result_listener);
}

}  // namespace bailando::testing

#define EXPECT_OK(expr) EXPECT_THAT((expr), ::bailando::testing::IsOk())
#define ASSERT_OK(expr) ASSERT_THAT((expr), ::bailando::testing::IsOk())

#define BAILANDO_TEST_CONCAT_INNER_(a, b) a##b
#define BAILANDO_TEST_CONCAT_(a, b) BAILANDO_TEST_CONCAT_INNER_(a, b)
// ASSERT_OK_AND_ASSIGN(lhs, expr): fails the test (and returns) when the StatusOr is not OK.
#define ASSERT_OK_AND_ASSIGN(lhs, expr) \
  BAILANDO_ASSERT_OK_AND_ASSIGN_IMPL_(BAILANDO_TEST_CONCAT_(status_or_, __LINE__), lhs, expr)
#define BAILANDO_ASSERT_OK_AND_ASSIGN_IMPL_(status_or, lhs, expr) \
  auto status_or = (expr);                                        \
  ASSERT_THAT(status_or, ::bailando::testing::IsOk());            \
  lhs = std::move(status_or).value()
