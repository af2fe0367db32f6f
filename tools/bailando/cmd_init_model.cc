// `bailando init-model`: writes a seeded, randomly initialised model directory from a config.
#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/model/model_io.h"
#include "tools/bailando/args.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(init_model, "init-model", "write a randomly initialised model directory (benchmarks, tests)") {
  bailando::cli::ArgParser parser("init-model", "--config FILE --seed N --out DIR [--dtype f32|f16|bf16]");
  parser.AddFlag("config", "model config.json (e.g. configs/cc_motion_gpt.json)");
  parser.AddFlag("seed", "random seed (the same seed gives the same weights)");
  parser.AddFlag("out", "model directory to write (created if missing)");
  parser.AddFlag("dtype", "weight storage: f32, f16 or bf16 (16-bit is widened to f32 at load)", "f32");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;

  auto config_path = parser.String("config");
  auto seed = parser.Int("seed");
  auto out = parser.String("out");
  auto dtype_name = parser.String("dtype");
  for (const absl::Status& s : {config_path.status(), seed.status(), out.status(), dtype_name.status()}) {
    if (!s.ok()) {
      std::cerr << "error: " << s.message() << "\n";
      return bailando::cli::kExitBadInput;
    }
  }
  if (*seed < 0) {
    std::cerr << "error: --seed must be >= 0\n";
    return bailando::cli::kExitBadInput;
  }
  bailando::model::TensorDtype dtype;
  if (*dtype_name == "f32") {
    dtype = bailando::model::TensorDtype::kF32;
  } else if (*dtype_name == "f16") {
    dtype = bailando::model::TensorDtype::kF16;
  } else if (*dtype_name == "bf16") {
    dtype = bailando::model::TensorDtype::kBF16;
  } else {
    std::cerr << "error: --dtype must be f32, f16 or bf16 (got '" << *dtype_name << "')\n";
    return bailando::cli::kExitBadInput;
  }
  auto config = bailando::model::ModelConfig::ReadFile(*config_path);
  if (!config.ok()) {
    std::cerr << "error: " << config.status().message() << "\n";
    return bailando::cli::kExitBadInput;
  }
  auto model = bailando::model::InitModel(*config, static_cast<uint64_t>(*seed));
  if (!model.ok()) {
    std::cerr << "error: " << model.status().message() << "\n";
    return bailando::cli::kExitFailure;
  }
  if (absl::Status s = bailando::model::SaveModel(*model, *out, dtype); !s.ok()) {
    std::cerr << "error: " << s.message() << "\n";
    return bailando::cli::kExitFailure;
  }
  std::cerr << "wrote " << *out << ": " << config->ToString() << "; " << model->num_parameters()
            << " parameters (" << *dtype_name << ", seed " << *seed << ")\n";
  return bailando::cli::kExitOk;
}
