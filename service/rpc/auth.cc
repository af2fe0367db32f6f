// Bearer tokens (see auth.h).
#include "service/rpc/auth.h"

#include <openssl/crypto.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/file_io.h"

namespace bailando::service {
namespace {

constexpr size_t kMinTokenChars = 16;
constexpr absl::string_view kBearer = "Bearer ";

bool IsTokenChar(char c) {
  return absl::ascii_isalnum(static_cast<unsigned char>(c)) ||
         absl::string_view("._~+/=-").find(c) != absl::string_view::npos;
}

// Equal strings, in time that depends on the lengths only (OpenSSL's CRYPTO_memcmp: no early exit
// on the first difference, which would let a client find a token byte by byte).
bool ConstantTimeEquals(absl::string_view a, absl::string_view b) {
  if (a.size() != b.size()) return false;
  return a.empty() || CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

// The token of an "authorization: Bearer <token>" value; empty when it is not one.
absl::string_view OfferedToken(absl::string_view authorization) {
  if (!absl::StartsWith(authorization, kBearer)) return "";
  return authorization.substr(kBearer.size());
}

}  // namespace

absl::Status TokenAuthenticator::Load(const std::string& path) {
  absl::StatusOr<std::string> text = ReadFile(path, int64_t{1} << 20);
  if (!text.ok()) {
    return absl::Status(text.status().code(),
                        absl::StrCat("auth tokens file: ", text.status().message()));
  }
  auto tokens = std::make_shared<std::vector<std::string>>();
  int number = 0;
  for (absl::string_view line : absl::StrSplit(*text, '\n')) {
    ++number;
    const absl::string_view token = absl::StripAsciiWhitespace(line);
    if (token.empty() || token.front() == '#') continue;
    bool valid = token.size() >= kMinTokenChars;
    for (char c : token) valid = valid && IsTokenChar(c);
    if (!valid) {
      return absl::InvalidArgumentError(absl::StrCat("auth tokens file ", path, ", line ", number,
                                                     ": a token is at least ", kMinTokenChars,
                                                     " characters of A-Z a-z 0-9 . _ ~ + / = -"));
    }
    tokens->emplace_back(token);
  }
  if (tokens->empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("auth tokens file ", path, ": no tokens (every call would be refused)"));
  }
  std::lock_guard<std::mutex> lock(mu_);
  path_ = path;
  tokens_ = std::move(tokens);
  return absl::OkStatus();
}

absl::Status TokenAuthenticator::Reload() {
  std::string path;
  {
    std::lock_guard<std::mutex> lock(mu_);
    path = path_;
  }
  if (path.empty()) return absl::FailedPreconditionError("no auth tokens file is configured");
  return Load(path);
}

bool TokenAuthenticator::enabled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return tokens_ != nullptr;
}

absl::Status TokenAuthenticator::Check(const grpc::CallbackServerContext& context) const {
  std::shared_ptr<const std::vector<std::string>> tokens;
  {
    std::lock_guard<std::mutex> lock(mu_);
    tokens = tokens_;
  }
  if (tokens == nullptr) return absl::OkStatus();
  const auto& metadata = context.client_metadata();
  const auto found = metadata.find("authorization");
  if (found == metadata.end()) {
    return absl::UnauthenticatedError(
        "this server requires a bearer token: send the metadata 'authorization: Bearer <token>'");
  }
  const absl::string_view value(found->second.data(), found->second.size());
  if (!absl::StartsWith(value, kBearer)) {
    return absl::UnauthenticatedError("the authorization metadata is not 'Bearer <token>'");
  }
  const absl::string_view offered = OfferedToken(value);
  bool accepted = false;
  for (const std::string& token : *tokens) accepted |= ConstantTimeEquals(offered, token);
  if (!accepted) return absl::UnauthenticatedError("the bearer token is not valid on this server");
  return absl::OkStatus();
}

std::string TokenAuthenticator::ClientKey(const grpc::CallbackServerContext& context) const {
  if (!enabled()) return "";
  const auto& metadata = context.client_metadata();
  const auto found = metadata.find("authorization");
  if (found == metadata.end()) return "";
  return std::string(OfferedToken(absl::string_view(found->second.data(), found->second.size())));
}

}  // namespace bailando::service
