// Command-line flags of bailando-server; each is also settable from the environment variable
// BAILANDO_<FLAG NAME IN UPPER CASE> (e.g. BAILANDO_MAX_BATCH=16). The command line wins.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "service/config/server_config.h"

namespace bailando::service {

// The flag names (without "--"), in the order of ServerConfig.
const std::vector<std::string>& ServerFlagNames();
// "max_batch" -> "BAILANDO_MAX_BATCH".
std::string EnvironmentVariableFor(const std::string& flag_name);
// Sets every flag whose environment variable is present. INVALID_ARGUMENT names the variable and
// the parse error; call before absl::ParseCommandLine so that explicit flags override.
absl::Status ApplyEnvironmentToFlags();
// The current flag values as a config (not yet validated).
ServerConfig ServerConfigFromFlags();

}  // namespace bailando::service
