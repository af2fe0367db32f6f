// The bailando-client command line, as a function so that tests can run it in-process.
#pragma once

#include <unistd.h>

#include <atomic>
#include <ostream>
#include <string>
#include <vector>

namespace bailando::client {

// What the command line reads besides its arguments.
struct CliIo {
  int stdin_fd = STDIN_FILENO;  // `--pcm -` reads this descriptor
  // --live / --pcm: once true, the input ends (half-close) and the dance so far is written
  // (main() sets it on the first SIGINT).
  const std::atomic<bool>* stop_input = nullptr;
};

// args excludes the program name. Returns an exit code from client/exit_codes.h. `out` gets the
// summary (and --info), `err` errors and the progress bar (only when `err_is_tty`).
int RunClientCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
                 bool err_is_tty);
int RunClientCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
                 bool err_is_tty, const CliIo& io);

// The --help text.
std::string ClientUsage();

}  // namespace bailando::client
