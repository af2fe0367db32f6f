// bailando-server: serves Bailando dance generation over gRPC. Flags (or BAILANDO_* environment
// variables) configure it; SIGTERM/SIGINT drain it and it exits 0; SIGHUP re-reads
// --auth_tokens_file and --model_repository. Exit 1: the model failed to load or an address could
// not be bound; exit 2: bad flags.
#include <signal.h>

#include <cerrno>
#include <ctime>
#include <iostream>
#include <string>

#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "service/config/server_flags.h"
#include "service/facade_backend.h"
#include "service/observability/logging.h"
#include "service/server.h"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadArguments = 2;

}  // namespace

int main(int argc, char** argv) {
  using namespace bailando::service;
  // Signals are taken synchronously by this thread (sigtimedwait below); every thread started
  // later inherits the mask, so none of them is interrupted.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  absl::SetProgramUsageMessage(
      "bailando-server --model_dir DIR | --model_repository DIR [--listen HOST:PORT]\n"
      "                [--metrics_listen HOST:PORT] ...\n"
      "Every flag can also be set through BAILANDO_<FLAG_NAME> (e.g. BAILANDO_MAX_BATCH=16).");
  absl::Status from_env = ApplyEnvironmentToFlags();
  if (!from_env.ok()) {
    std::cerr << "bailando-server: " << from_env.message() << "\n";
    return kExitBadArguments;
  }
  absl::ParseCommandLine(argc, argv);
  const ServerConfig config = ServerConfigFromFlags();
  absl::Status valid = config.Validate();
  if (!valid.ok()) {
    std::cerr << "bailando-server: " << valid.message() << "\n";
    return kExitBadArguments;
  }
  LogInfo(
      absl::StrCat(ServerVersion(), "; effective config:\n  ",
                   absl::StrReplaceAll(config.ToString().substr(0, config.ToString().size() - 1),
                                       {{"\n", "\n  "}})));

  absl::StatusOr<std::unique_ptr<DanceServer>> server = DanceServer::Start(config, FacadeBackend());
  if (!server.ok()) {
    LogError(absl::StrCat("cannot start: ", server.status().ToString()));
    return kExitFailure;
  }
  LogInfo(absl::StrCat("listening on port ", (*server)->port(),
                       (*server)->metrics_port() > 0
                           ? absl::StrCat(", metrics on port ", (*server)->metrics_port())
                           : std::string(", no metrics endpoint"),
                       "; loading the model (health NOT_SERVING until loaded)"));
  if (const HttpGateway* http = (*server)->http_gateway(); http != nullptr) {
    LogInfo(absl::StrCat("HTTP gateway listening on port ", http->port(),
                         http->serves_page()
                             ? absl::StrCat(", web page from ", http->web_root())
                             : absl::StrCat(", no web page (", http->web_root(), " is missing)")));
  }

  bool model_known = false;
  while (true) {
    timespec tick{0, 200 * 1000 * 1000};
    const int signal = sigtimedwait(&signals, nullptr, &tick);
    if (signal == SIGHUP) {
      // The model thread re-reads the repository (this thread only asks: no load blocks the
      // signal loop).
      if (!config.model_repository.empty()) {
        (*server)->RequestModelReload();
        LogInfo("SIGHUP: re-reading the model repository");
      }
      if (config.auth_tokens_file.empty()) continue;
      const absl::Status reloaded = (*server)->ReloadTokens();
      if (reloaded.ok()) {
        LogInfo("SIGHUP: auth tokens reloaded");
      } else {
        LogError(absl::StrCat("SIGHUP: auth tokens not reloaded (the old ones stay): ",
                              reloaded.ToString()));
      }
      continue;
    }
    if (signal == SIGTERM || signal == SIGINT) {
      LogInfo(absl::StrCat("received ", signal == SIGTERM ? "SIGTERM" : "SIGINT", "; draining"));
      (*server)->Drain();
      return kExitOk;
    }
    if (!model_known) {
      absl::Status loaded = (*server)->WaitForModel(absl::ZeroDuration());
      if (loaded.ok()) {
        model_known = true;
        LogInfo("serving");
      } else if (loaded.code() != absl::StatusCode::kDeadlineExceeded) {
        (*server)->Shutdown();
        return kExitFailure;
      }
    }
  }
}
