// `bailando generate`: offline dance generation from music features with a model directory.
#include <chrono>
#include <cmath>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/common/npy.h"
#include "core/generation/dance_model.h"
#include "tools/bailando/args.h"
#include "tools/bailando/command.h"

namespace {

using bailando::cli::kExitBadInput;
using bailando::cli::kExitFailure;
using bailando::cli::kExitOk;

// Bad arguments / input data / model files are exit 2; everything else (I/O, internal) exit 1.
int Fail(const absl::Status& status) {
  std::cerr << "error: " << status.message() << "\n";
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kFailedPrecondition:
      return kExitBadInput;
    default:
      return kExitFailure;
  }
}

}  // namespace

BAILANDO_COMMAND(generate, "generate", "music features (.npy) -> dance joints (.npy) with a model directory") {
  bailando::cli::ArgParser parser(
      "generate",
      "--model DIR --features music.npy [--start-codes U,D] [--shift S] --out joints.npy [--codes-out codes.npy]");
  parser.AddFlag("model", "model directory (config.json + weights.safetensors)");
  parser.AddFlag("features", "music features, (N, 438) float32 or float64 at 7.5 frames/s, N >= 2");
  parser.AddFlag("start-codes", "start codes UP,DOWN (default: the model config's, 423,12 for AIST++)");
  parser.AddFlag("shift", "0 = the default sliding window; S in [1, block_size - 2] = the cyclic window", "0");
  parser.AddFlag("out", "output: (8N, 24, 3) float32 world joint positions (60 frames/s)");
  parser.AddFlag("codes-out", "optional output: (2, N) int64 codes, row 0 upper body, row 1 lower body");
  parser.AddFlag("threads", "intra-op threads (0 = LibTorch's default)", "0");
  if (int rc = bailando::cli::ParseOrExit(parser, args); rc >= 0) return rc;

  auto model_dir = parser.String("model");
  auto features_path = parser.String("features");
  auto out_path = parser.String("out");
  auto shift = parser.Int("shift");
  auto threads = parser.Int("threads");
  for (const absl::Status& s : {model_dir.status(), features_path.status(), out_path.status(), shift.status(),
                                threads.status()}) {
    if (!s.ok()) return Fail(s);
  }
  if (*shift < 0 || *shift > (1 << 20) || *threads < 0 || *threads > 1024) {
    return Fail(absl::InvalidArgumentError("--shift and --threads must be small non-negative integers"));
  }
  bailando::SessionOptions options;
  options.shift = static_cast<int>(*shift);
  if (parser.Has("start-codes")) {
    auto codes = parser.IntList("start-codes");
    if (!codes.ok()) return Fail(codes.status());
    if (codes->size() != 2) return Fail(absl::InvalidArgumentError("--start-codes must be two integers UP,DOWN"));
    options.start_up = (*codes)[0];
    options.start_down = (*codes)[1];
  }

  auto music = bailando::ReadNpy(*features_path);
  if (!music.ok()) return Fail(absl::InvalidArgumentError(absl::StrCat(*features_path, ": ", music.status().message())));
  if (music->dtype != bailando::NpyDtype::kFloat32 && music->dtype != bailando::NpyDtype::kFloat64) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(*features_path, ": dtype ", bailando::NpyDtypeName(music->dtype),
                                                        ", expected float32 or float64")));
  }
  if (music->shape.size() != 2 || music->shape[1] != bailando::kMusicFeatureDim) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(*features_path, ": shape ", music->ShapeString(),
                                                        ", expected (N, ", bailando::kMusicFeatureDim, ")")));
  }
  const int64_t frames = music->shape[0];
  if (frames < 2) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(*features_path, ": ", frames,
                                                        " music frames; generation needs at least 2")));
  }
  std::vector<float> features = music->ToFloat();
  for (size_t i = 0; i < features.size(); ++i) {
    if (!std::isfinite(features[i])) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(*features_path, ": frame ", i / bailando::kMusicFeatureDim,
                                                          ", feature ", i % bailando::kMusicFeatureDim,
                                                          " is not finite (or overflows float32)")));
    }
  }

  bailando::LoadOptions load_options;
  load_options.intra_op_threads = static_cast<int>(*threads);
  auto model = bailando::DanceModel::Load(*model_dir, load_options);
  if (!model.ok()) return Fail(model.status());

  const auto start = std::chrono::steady_clock::now();
  auto codes = (*model)->Generate(features, frames, options);
  if (!codes.ok()) return Fail(codes.status());
  auto joints = (*model)->DecodeJoints(*codes);
  if (!joints.ok()) return Fail(joints.status());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const int64_t n = static_cast<int64_t>(codes->up.size());
  const int64_t dance_frames = n * (*model)->info().frames_per_code;
  if (absl::Status s = bailando::WriteNpy(*out_path, bailando::MakeNpy(*joints, {dance_frames, bailando::kNumJoints, 3}));
      !s.ok()) {
    std::cerr << "error: " << s.message() << "\n";
    return kExitFailure;
  }
  if (parser.Has("codes-out")) {
    std::vector<int64_t> both(codes->up);
    both.insert(both.end(), codes->down.begin(), codes->down.end());
    if (absl::Status s = bailando::WriteNpy(*parser.String("codes-out"), bailando::MakeNpy(both, {2, n})); !s.ok()) {
      std::cerr << "error: " << s.message() << "\n";
      return kExitFailure;
    }
  }
  std::cerr << "generated " << n << " codes -> " << dance_frames << " frames (" << dance_frames / bailando::kDanceFps
            << " s of dance) in " << seconds << " s\n";
  return kExitOk;
}
