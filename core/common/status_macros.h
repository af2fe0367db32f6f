// Early-return helpers for absl::Status / absl::StatusOr (absl 20220623 has no public ones).
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define BAILANDO_CONCAT_INNER_(a, b) a##b
#define BAILANDO_CONCAT_(a, b) BAILANDO_CONCAT_INNER_(a, b)

// RETURN_IF_ERROR(expr): evaluates a Status expression and returns it if not OK.
#define RETURN_IF_ERROR(expr)                            \
  do {                                                   \
    ::absl::Status bailando_status_ = (expr);            \
    if (!bailando_status_.ok()) return bailando_status_; \
  } while (0)

// ASSIGN_OR_RETURN(lhs, expr): `lhs = *expr` when expr (a StatusOr) is OK, else returns its status.
#define ASSIGN_OR_RETURN(lhs, expr) \
  BAILANDO_ASSIGN_OR_RETURN_IMPL_(BAILANDO_CONCAT_(bailando_statusor_, __LINE__), lhs, expr)
#define BAILANDO_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                                    \
  if (!statusor.ok()) return std::move(statusor).status();   \
  lhs = std::move(statusor).value()
