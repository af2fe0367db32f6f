// bailando-client: streams music to bailando-server and writes the dance (see --help).
#include <unistd.h>

#include <iostream>
#include <string>
#include <vector>

#include "client/client_cli.h"

int main(int argc, char** argv) {
  return bailando::client::RunClientCli(std::vector<std::string>(argv + 1, argv + argc), std::cout,
                                        std::cerr, isatty(STDERR_FILENO) != 0);
}
