// Bearer-token authentication of the DanceService RPCs (--auth_tokens_file): a call must carry
// `authorization: Bearer <token>` with one of the file's tokens, or it gets UNAUTHENTICATED before
// it costs anything (no slot, no buffer, no featurizer job). Health and reflection stay open (the
// orchestrator's probes carry no token). The file is re-read on SIGHUP (bailando-server), so that
// tokens rotate without a restart.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"

namespace bailando::service {

class TokenAuthenticator {
 public:
  // Disabled (every call passes) until Load() succeeds with a path.
  TokenAuthenticator() = default;

  // Reads `path`: one token per line; blank lines and lines starting with '#' are skipped; tokens
  // are at least 16 characters of [A-Za-z0-9._~+/=-]. INVALID_ARGUMENT naming the file and line;
  // on error the tokens in use stay as they were.
  absl::Status Load(const std::string& path);
  // Load() of the last path again (SIGHUP).
  absl::Status Reload();
  bool enabled() const;

  // OK, or UNAUTHENTICATED saying what is missing or wrong (never echoing the token).
  absl::Status Check(const grpc::CallbackServerContext& context) const;
  // Whose call it is, for the per-token limit (Admission): the bearer token the call carries
  // (Check()ed before), or "" (Admission::kAnonymousClient) while authentication is off.
  std::string ClientKey(const grpc::CallbackServerContext& context) const;

 private:
  mutable std::mutex mu_;
  std::string path_;
  std::shared_ptr<const std::vector<std::string>> tokens_;  // null = disabled
};

}  // namespace bailando::service
