// `bailando`: the offline tool (generate, features, init-model, training, corpus). Sub-commands
// live in cmd_*.cc and register themselves; this file only dispatches.
#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "tools/bailando/command.h"

namespace bailando::cli {

std::vector<Command>& CommandRegistry() {
  static std::vector<Command> registry;
  return registry;
}

CommandRegistrar::CommandRegistrar(std::string name, std::string summary, CommandFn run) {
  CommandRegistry().push_back(Command{std::move(name), std::move(summary), std::move(run)});
}

}  // namespace bailando::cli

namespace {

void PrintUsage(std::ostream& out) {
  auto commands = bailando::cli::CommandRegistry();
  std::sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  out << "usage: bailando COMMAND [options]   (bailando COMMAND --help for its options)\n\ncommands:\n";
  for (const auto& c : commands) {
    out << "  " << c.name << std::string(c.name.size() < 14 ? 14 - c.name.size() : 1, ' ') << c.summary << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintUsage(std::cerr);
    return bailando::cli::kExitBadInput;
  }
  std::string name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    PrintUsage(std::cout);
    return bailando::cli::kExitOk;
  }
  for (const auto& c : bailando::cli::CommandRegistry()) {
    if (c.name == name) {
      return c.run(std::vector<std::string>(argv + 2, argv + argc));
    }
  }
  std::cerr << "error: unknown command '" << name << "'\n";
  PrintUsage(std::cerr);
  return bailando::cli::kExitBadInput;
}
