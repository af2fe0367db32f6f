// Server log lines on stderr: "2024-01-01T12:00:00.123Z I message" (absl 20220623 has no logging
// library). Thread-safe; one line per call.
#pragma once

#include <string_view>

namespace bailando::service {

void LogInfo(std::string_view message);
void LogError(std::string_view message);

}  // namespace bailando::service
