// `bailando`: the offline tool (generation, features, export, training, corpus, evaluation).
// Sub-commands live in cmd_*.cc and register themselves; this file parses and dispatches.
#include <algorithm>
#include <iostream>

#include "core/common/exit_codes.h"
#include "tools/bailando/command.h"

namespace bailando::cli {

std::vector<CommandInfo>& CommandRegistry() {
  static std::vector<CommandInfo> registry;
  return registry;
}

}  // namespace bailando::cli

int main(int argc, char** argv) {
  using bailando::cli::Command;
  using bailando::cli::CommandInfo;
  std::vector<CommandInfo> commands = bailando::cli::CommandRegistry();
  std::sort(commands.begin(), commands.end(),
            [](const CommandInfo& a, const CommandInfo& b) { return a.name < b.name; });

  CLI::App app(
      "bailando: music-driven 3D dance generation (Bailando, CVPR 2022), offline tool.\n"
      "Exit codes: 0 ok, 1 runtime failure, 2 bad arguments or input.",
      "bailando");
  app.require_subcommand(1);
  std::vector<std::pair<CLI::App*, std::unique_ptr<Command>>> parsers;
  for (const CommandInfo& info : commands) {
    std::unique_ptr<Command> command = info.make();
    CLI::App* sub = app.add_subcommand(info.name, info.summary);
    command->AddOptions(*sub);
    parsers.emplace_back(sub, std::move(command));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
      app.exit(e);  // --help
      return bailando::kExitOk;
    }
    std::string command = "bailando";
    for (const auto& [sub, unused] : parsers) {
      if (sub->parsed()) command += " " + sub->get_name();
    }
    std::cerr << "error: " << e.what() << " (see '" << command << " --help')\n";
    return bailando::kExitBadInput;
  }
  for (const auto& [sub, command] : parsers) {
    if (!sub->parsed()) continue;
    const absl::Status status = command->Run();
    if (!status.ok()) std::cerr << "error: " << status.message() << "\n";
    return bailando::ExitCodeFor(status);
  }
  return bailando::kExitBadInput;  // unreachable: require_subcommand(1)
}
