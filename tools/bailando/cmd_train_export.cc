// `bailando export-model`: rewrites a (trained) model directory with another weight storage dtype,
// e.g. the F32 finetune-ac output as the F16 model shipped in models/demo/.
#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/train/model_export.h"
#include "tools/bailando/cmd_train_common.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(export_model, "export-model", "copy a model directory with f32 / f16 / bf16 weight storage") {
  bailando::cli::ArgParser parser("export-model", "--model DIR --out DIR [--storage f16] [--name NAME]");
  parser.AddFlag("model", "model directory to export");
  parser.AddFlag("out", "output model directory (created; its config.json and weights are replaced)");
  parser.AddFlag("storage", "f32 | f16 | bf16", "f16");
  parser.AddFlag("name", "set the config's name");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;
  auto model = parser.String("model");
  auto out = parser.String("out");
  auto storage_name = parser.String("storage");
  for (const absl::Status& s : {model.status(), out.status(), storage_name.status()}) {
    if (!s.ok()) return bailando::cli::FailWith(s);
  }
  auto storage = bailando::cli::ParseStorage(*storage_name);
  if (!storage.ok()) return bailando::cli::FailWith(storage.status());
  std::string name;
  if (parser.Has("name")) name = *parser.String("name");
  auto summary = bailando::train::ExportModel(*model, *out, *storage, name);
  if (!summary.ok()) return bailando::cli::FailWith(summary.status());
  std::cerr << "exported " << *model << " -> " << *out << ": " << *summary << "\n";
  return bailando::cli::kExitOk;
}
