// `bailando model-info`: loads a model directory (validating every tensor) and prints what it is.
#include <iostream>

#include "core/generation/dance_model.h"
#include "tools/bailando/args.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(model_info, "model-info", "validate a model directory and print its summary") {
  bailando::cli::ArgParser parser("model-info", "--model DIR");
  parser.AddFlag("model", "model directory (config.json + weights.safetensors)");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;
  auto dir = parser.String("model");
  if (!dir.ok()) {
    std::cerr << "error: " << dir.status().message() << "\n";
    return bailando::cli::kExitBadInput;
  }
  auto model = bailando::DanceModel::Load(*dir);
  if (!model.ok()) {
    std::cerr << "error: " << model.status().message() << "\n";
    return model.status().code() == absl::StatusCode::kInternal ? bailando::cli::kExitFailure
                                                                 : bailando::cli::kExitBadInput;
  }
  const bailando::ModelInfo& info = (*model)->info();
  std::cout << "name: " << info.name << "\n"
            << "parameters: " << info.num_parameters << "\n"
            << "codebooks: up " << info.codebook_size_up << ", down " << info.codebook_size_down << "\n"
            << "block_size: " << info.block_size << "\n"
            << "frames_per_code: " << info.frames_per_code << "\n"
            << "default_start_codes: " << info.default_start_up << "," << info.default_start_down << "\n"
            << "critic: " << (info.has_critic ? "yes" : "no") << "\n"
            << "decode_context_codes: " << (*model)->decode_context_codes() << "\n";
  return bailando::cli::kExitOk;
}
