// bailando-client: streams music to bailando-server and writes the dance (see --help).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "client/client_cli.h"

namespace {

std::atomic<bool> stop_input{false};

// A live input runs until it ends; the first Ctrl-C ends it (the dance so far is flushed and
// written), the second one kills the process as usual.
extern "C" void OnInterrupt(int) {
  if (stop_input.exchange(true)) {
    signal(SIGINT, SIG_DFL);
    raise(SIGINT);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  bailando::client::CliIo io;
  const bool live = std::any_of(args.begin(), args.end(), [](const std::string& a) {
    return absl::StartsWith(a, "--live") || absl::StartsWith(a, "--pcm");
  });
  if (live) {
    static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");
    struct sigaction action {};
    action.sa_handler = OnInterrupt;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    io.stop_input = &stop_input;
  }
  return bailando::client::RunClientCli(args, std::cout, std::cerr, isatty(STDERR_FILENO) != 0, io);
}
