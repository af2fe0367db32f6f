// Sub-command registry of the `bailando` tool: each cmd_*.cc registers itself at static-init time.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace bailando::cli {

// Exit codes shared by every sub-command, so that scripts can tell failures apart.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;    // runtime failure (I/O, model error)
inline constexpr int kExitBadInput = 2;   // bad arguments or bad input data

// args excludes the program and sub-command names.
using CommandFn = std::function<int(const std::vector<std::string>& args)>;

struct Command {
  std::string name;
  std::string summary;  // one line for `bailando --help`
  CommandFn run;
};

std::vector<Command>& CommandRegistry();

struct CommandRegistrar {
  CommandRegistrar(std::string name, std::string summary, CommandFn run);
};

}  // namespace bailando::cli

// BAILANDO_COMMAND(init_model, "init-model", "summary") { ...body using `args`... }
#define BAILANDO_COMMAND(ident, name, summary)                                          \
  static int BailandoCommand_##ident(const std::vector<std::string>& args);             \
  static ::bailando::cli::CommandRegistrar bailando_registrar_##ident(name, summary,    \
                                                                      BailandoCommand_##ident); \
  static int BailandoCommand_##ident(const std::vector<std::string>& args)
