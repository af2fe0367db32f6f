// Implementation of the sub-command flag parser.
#include "tools/bailando/args.h"

#include <iostream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/match.h"
#include "tools/bailando/command.h"

namespace bailando::cli {

void ArgParser::AddFlag(const std::string& name, const std::string& help, std::optional<std::string> default_value) {
  specs_[name] = Spec{help, false, std::move(default_value)};
  flag_order_.push_back(name);
}

void ArgParser::AddSwitch(const std::string& name, const std::string& help) {
  specs_[name] = Spec{help, true, std::nullopt};
  flag_order_.push_back(name);
}

void ArgParser::AddPositional(const std::string& name, const std::string& help) {
  positional_specs_.emplace_back(name, help);
}

absl::Status ArgParser::Parse(const std::vector<std::string>& args) {
  size_t next_positional = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      help_requested_ = true;
      return absl::OkStatus();
    }
    if (absl::StartsWith(a, "--")) {
      std::string name = a.substr(2);
      std::optional<std::string> value;
      if (size_t eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      auto it = specs_.find(name);
      if (it == specs_.end()) {
        return absl::InvalidArgumentError(absl::StrCat("unknown flag --", name, " (see `bailando ", command_, " --help`)"));
      }
      if (it->second.is_switch) {
        if (value) return absl::InvalidArgumentError(absl::StrCat("--", name, " takes no value"));
        values_[name] = "1";
        continue;
      }
      if (!value) {
        if (i + 1 >= args.size()) return absl::InvalidArgumentError(absl::StrCat("--", name, " needs a value"));
        value = args[++i];
      }
      values_[name] = *value;
      continue;
    }
    if (next_positional >= positional_specs_.size()) {
      return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", a, "' (see `bailando ", command_, " --help`)"));
    }
    values_[positional_specs_[next_positional++].first] = a;
  }
  if (next_positional < positional_specs_.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("missing argument ", positional_specs_[next_positional].first, " (see `bailando ", command_, " --help`)"));
  }
  return absl::OkStatus();
}

std::string ArgParser::HelpText() const {
  std::string out = absl::StrCat("usage: bailando ", command_, " ", usage_, "\n");
  for (const auto& [name, help] : positional_specs_) absl::StrAppend(&out, "  ", name, "\n      ", help, "\n");
  for (const std::string& name : flag_order_) {
    const Spec& s = specs_.at(name);
    absl::StrAppend(&out, "  --", name, s.is_switch ? "" : " VALUE", "\n      ", s.help);
    if (s.default_value) absl::StrAppend(&out, " (default: ", *s.default_value, ")");
    absl::StrAppend(&out, "\n");
  }
  return out;
}

bool ArgParser::Has(const std::string& name) const {
  if (values_.count(name)) return true;
  auto it = specs_.find(name);
  return it != specs_.end() && it->second.default_value.has_value();
}

bool ArgParser::Switch(const std::string& name) const { return values_.count(name) > 0; }

absl::StatusOr<std::string> ArgParser::String(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  if (auto it = specs_.find(name); it != specs_.end() && it->second.default_value) return *it->second.default_value;
  return absl::InvalidArgumentError(absl::StrCat("--", name, " is required (see `bailando ", command_, " --help`)"));
}

absl::StatusOr<int64_t> ArgParser::Int(const std::string& name) const {
  absl::StatusOr<std::string> s = String(name);
  if (!s.ok()) return s.status();
  int64_t v = 0;
  if (!absl::SimpleAtoi(*s, &v)) return absl::InvalidArgumentError(absl::StrCat("--", name, ": '", *s, "' is not an integer"));
  return v;
}

absl::StatusOr<double> ArgParser::Double(const std::string& name) const {
  absl::StatusOr<std::string> s = String(name);
  if (!s.ok()) return s.status();
  double v = 0;
  if (!absl::SimpleAtod(*s, &v)) return absl::InvalidArgumentError(absl::StrCat("--", name, ": '", *s, "' is not a number"));
  return v;
}

absl::StatusOr<std::vector<int64_t>> ArgParser::IntList(const std::string& name) const {
  absl::StatusOr<std::string> s = String(name);
  if (!s.ok()) return s.status();
  std::vector<int64_t> out;
  for (absl::string_view part : absl::StrSplit(*s, ',')) {
    int64_t v = 0;
    if (!absl::SimpleAtoi(part, &v)) {
      return absl::InvalidArgumentError(absl::StrCat("--", name, ": '", part, "' is not an integer"));
    }
    out.push_back(v);
  }
  return out;
}

int ParseOrExit(ArgParser& parser, const std::vector<std::string>& args) {
  absl::Status st = parser.Parse(args);
  if (!st.ok()) {
    std::cerr << "error: " << st.message() << "\n";
    return kExitBadInput;
  }
  if (parser.help_requested()) {
    std::cout << parser.HelpText();
    return kExitOk;
  }
  return -1;
}

}  // namespace bailando::cli
