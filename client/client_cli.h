// The bailando-client command line, as a function so that tests can run it in-process.
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace bailando::client {

// args excludes the program name. Returns an exit code from client/exit_codes.h. `out` gets the
// summary (and --info), `err` errors and the progress bar (only when `err_is_tty`).
int RunClientCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
                 bool err_is_tty);

// The --help text.
std::string ClientUsage();

}  // namespace bailando::client
