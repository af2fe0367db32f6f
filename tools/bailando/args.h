// A small flag parser for the `bailando` sub-commands: --name VALUE, --name=VALUE, --switch,
// positionals; typed accessors; every error names the flag and how to get help.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace bailando::cli {

class ArgParser {
 public:
  ArgParser(std::string command, std::string usage) : command_(std::move(command)), usage_(std::move(usage)) {}

  // Declarations (call before Parse). `help` is shown by --help.
  void AddFlag(const std::string& name, const std::string& help, std::optional<std::string> default_value = std::nullopt);
  void AddSwitch(const std::string& name, const std::string& help);
  void AddPositional(const std::string& name, const std::string& help);

  // Parses args; on failure the status message is ready to print. Sets help_requested().
  absl::Status Parse(const std::vector<std::string>& args);
  bool help_requested() const { return help_requested_; }
  std::string HelpText() const;

  bool Has(const std::string& name) const;  // given on the command line (or has a default)
  bool Switch(const std::string& name) const;
  absl::StatusOr<std::string> String(const std::string& name) const;  // error if missing
  absl::StatusOr<int64_t> Int(const std::string& name) const;
  absl::StatusOr<double> Double(const std::string& name) const;
  // Comma-separated integers, e.g. "423,12".
  absl::StatusOr<std::vector<int64_t>> IntList(const std::string& name) const;

 private:
  struct Spec {
    std::string help;
    bool is_switch = false;
    std::optional<std::string> default_value;
  };
  std::string command_, usage_;
  std::map<std::string, Spec> specs_;
  std::vector<std::string> flag_order_;
  std::vector<std::pair<std::string, std::string>> positional_specs_;
  std::map<std::string, std::string> values_;
  bool help_requested_ = false;
};

// Runs the common pattern: parse, print help (exit 0) or the error (exit 2). Returns -1 to go on.
int ParseOrExit(ArgParser& parser, const std::vector<std::string>& args);

}  // namespace bailando::cli
