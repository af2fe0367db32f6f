// `bailando render-preview`: a stick-figure MP4 (with the music) or GIF of a joint sequence.
#include <iostream>

#include "absl/strings/str_format.h"
#include "core/common/constants.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/render/preview_file.h"
#include "tools/bailando/command.h"

namespace bailando::cli {
namespace {

class RenderPreviewCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--joints", joints_path_,
                   ".npy of world joint positions, (T, 24, 3) or (T, 72), metres, y up")
        ->required();
    app.add_option("--audio", options_.audio_path, "music to mux into an MP4 (ignored for GIF)");
    app.add_option("--out", out_,
                   "output .mp4 (needs ffmpeg; falls back to .gif without it) or .gif")
        ->required();
    app.add_option("--fps", options_.fps, "output frames per second")
        ->check(CLI::Range(1.0, 240.0))
        ->capture_default_str();
    app.add_option("--joints-fps", options_.joints_fps, "frame rate of the joints")
        ->check(CLI::Range(1.0, 1000.0))
        ->capture_default_str();
    app.add_option("--size", size_, "width and height in pixels (even)")
        ->check(CLI::Range(16, 4096))
        ->capture_default_str();
    app.add_option("--yaw", options_.view.view_yaw_degrees, "camera yaw in degrees (0 = front)")
        ->capture_default_str();
  }

  absl::Status Run() override {
    ASSIGN_OR_RETURN(const FloatRows joints,
                     ReadFloatRows(joints_path_, {kNumJoints, 3}, /*min_rows=*/1));
    options_.view.width = options_.view.height = size_;
    ASSIGN_OR_RETURN(
        const render::PreviewResult result,
        render::WritePreview(joints.values, static_cast<int>(joints.rows), out_, options_));
    if (!result.note.empty()) std::cerr << "render-preview: " << result.note << "\n";
    std::cout << absl::StrFormat(
        "wrote %s (%d frames at %.6g fps%s)\n", result.path, result.frames, options_.fps,
        result.is_video && !options_.audio_path.empty() ? ", with audio" : "");
    return absl::OkStatus();
  }

 private:
  std::string joints_path_, out_;
  int size_ = 480;
  render::PreviewFileOptions options_;
};

BAILANDO_REGISTER_COMMAND(RenderPreviewCommand, "render-preview",
                          "draw joints (T, 24, 3) as a stick-figure MP4 or GIF");

}  // namespace
}  // namespace bailando::cli
