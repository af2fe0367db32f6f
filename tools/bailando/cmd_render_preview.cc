// `bailando render-preview`: a stick-figure MP4 (with the music) or GIF of a joint sequence.
#include <iostream>

#include "absl/strings/str_format.h"
#include "core/common/npy.h"
#include "core/corpus/preview_file.h"
#include "core/corpus/skeleton.h"
#include "tools/bailando/args.h"
#include "tools/bailando/command.h"

BAILANDO_COMMAND(render_preview, "render-preview",
                 "draw joints (T, 24, 3) as a stick-figure MP4 or GIF") {
  namespace cli = bailando::cli;
  namespace corpus = bailando::corpus;
  cli::ArgParser parser(
      "render-preview",
      "bailando render-preview --joints joints.npy [--audio FILE] --out preview.mp4|preview.gif");
  parser.AddFlag("joints", ".npy of world joint positions, (T, 24, 3) or (T, 72), metres, y up");
  parser.AddFlag("audio", "music to mux into an MP4 (ignored for GIF)");
  parser.AddFlag("out", "output .mp4 (needs ffmpeg; falls back to .gif without it) or .gif");
  parser.AddFlag("fps", "output frames per second", "30");
  parser.AddFlag("joints-fps", "frame rate of the joints", "60");
  parser.AddFlag("size", "width and height in pixels (even)", "480");
  parser.AddFlag("yaw", "camera yaw in degrees (0 = front view)", "25");
  if (int code = cli::ParseOrExit(parser, args); code >= 0) return code;

  auto fail = [](const absl::Status& status, int code) {
    std::cerr << "render-preview: " << status.message() << "\n";
    return code;
  };
  auto joints_path = parser.String("joints");
  auto out = parser.String("out");
  auto fps = parser.Double("fps");
  auto joints_fps = parser.Double("joints-fps");
  auto size = parser.Int("size");
  auto yaw = parser.Double("yaw");
  for (const absl::Status& s : {joints_path.status(), out.status(), fps.status(),
                                joints_fps.status(), size.status(), yaw.status()}) {
    if (!s.ok()) return fail(s, cli::kExitBadInput);
  }
  auto array = bailando::ReadNpy(*joints_path);
  if (!array.ok()) return fail(array.status(), cli::kExitBadInput);
  const auto& shape = array->shape;
  const bool t24x3 = shape.size() == 3 && shape[1] == corpus::kNumJoints && shape[2] == 3;
  const bool t72 = shape.size() == 2 && shape[1] == corpus::kNumJoints * 3;
  if (!(t24x3 || t72) || shape[0] < 1) {
    return fail(
        absl::InvalidArgumentError(absl::StrFormat(
            "%s has shape %s; expected (T, 24, 3) or (T, 72)", *joints_path, array->ShapeString())),
        cli::kExitBadInput);
  }
  corpus::PreviewFileOptions options;
  options.fps = *fps;
  options.joints_fps = *joints_fps;
  options.view.width = options.view.height = static_cast<int>(*size);
  options.view.view_yaw_degrees = *yaw;
  if (parser.Has("audio")) options.audio_path = *parser.String("audio");
  const std::vector<float> joints = array->ToFloat();
  auto result = corpus::WritePreview(joints, static_cast<int>(shape[0]), *out, options);
  if (!result.ok()) {
    return fail(result.status(), result.status().code() == absl::StatusCode::kInvalidArgument
                                     ? cli::kExitBadInput
                                     : cli::kExitFailure);
  }
  if (!result->note.empty()) std::cerr << "render-preview: " << result->note << "\n";
  std::cout << absl::StrFormat(
      "wrote %s (%d frames at %.6g fps%s)\n", result->path, result->frames, options.fps,
      result->is_video && !options.audio_path.empty() ? ", with audio" : "");
  return cli::kExitOk;
}
