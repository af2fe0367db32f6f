// The `bailando` tool's sub-commands: each cmd_*.cc defines one Command and registers it with
// BAILANDO_REGISTER_COMMAND. main.cc builds one CLI11 parser from all of them, runs the chosen
// one and turns its Status into the exit code (core/common/exit_codes.h) in one place.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"

namespace bailando::cli {

class Command {
 public:
  virtual ~Command() = default;
  // Declares the options on the command's sub-app, bound to the object's members.
  virtual void AddOptions(CLI::App& app) = 0;
  // Runs after a successful parse. Progress goes to stderr, results to stdout; a non-OK status
  // is printed by main as "error: <message>".
  virtual absl::Status Run() = 0;
};

struct CommandInfo {
  std::string name;
  std::string summary;  // one line for `bailando --help`
  std::function<std::unique_ptr<Command>()> make;
};

std::vector<CommandInfo>& CommandRegistry();

struct CommandRegistrar {
  explicit CommandRegistrar(CommandInfo info) { CommandRegistry().push_back(std::move(info)); }
};

}  // namespace bailando::cli

// BAILANDO_REGISTER_COMMAND(GenerateCommand, "generate", "one-line summary");
#define BAILANDO_REGISTER_COMMAND(Class, name, summary)                      \
  static const ::bailando::cli::CommandRegistrar bailando_registrar_##Class( \
      {name, summary, [] { return std::unique_ptr<::bailando::cli::Command>(new Class()); }})
