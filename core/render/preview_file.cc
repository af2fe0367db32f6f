// Frame sampling and the MP4 / GIF choice for previews.
#include "core/render/preview_file.h"

#include <cmath>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/render/gif_writer.h"
#include "core/render/video_writer.h"

namespace bailando::render {
namespace {

// Output frame i shows the input frame nearest to time i / fps.
int SourceFrame(int output_frame, const PreviewFileOptions& options) {
  return static_cast<int>(std::lround(output_frame * options.joints_fps / options.fps));
}
int OutputFrames(int num_frames, const PreviewFileOptions& options) {
  return static_cast<int>(std::floor((num_frames - 1) / options.joints_fps * options.fps + 1e-9)) +
         1;
}

absl::Status WriteGif(const PreviewRenderer& renderer, const std::string& path,
                      const PreviewFileOptions& options, int frames) {
  ASSIGN_OR_RETURN(auto gif, GifWriter::Create(path, options.view.width, options.view.height));
  for (int i = 0; i < frames; ++i) {
    // GIF delays are whole centiseconds; rounding the running time keeps the average rate exact.
    const int delay = static_cast<int>(std::lround(100.0 * (i + 1) / options.fps) -
                                       std::lround(100.0 * i / options.fps));
    RETURN_IF_ERROR(gif->AddFrame(renderer.Render(SourceFrame(i, options)), delay));
  }
  return gif->Finish();
}

absl::Status WriteMp4(const PreviewRenderer& renderer, const std::string& path,
                      const PreviewFileOptions& options, int frames) {
  VideoOptions video;
  video.width = options.view.width;
  video.height = options.view.height;
  video.fps = options.fps;
  video.audio_path = options.audio_path;
  video.ffmpeg = options.ffmpeg;
  ASSIGN_OR_RETURN(auto writer, VideoWriter::Start(path, video));
  for (int i = 0; i < frames; ++i)
    RETURN_IF_ERROR(writer->AddFrame(renderer.Render(SourceFrame(i, options))));
  return writer->Finish();
}

}  // namespace

absl::StatusOr<PreviewResult> WritePreview(absl::Span<const float> joints, int num_frames,
                                           const std::string& out_path,
                                           const PreviewFileOptions& options) {
  if (!(options.fps > 0 && options.fps <= 120) || !(options.joints_fps > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("preview fps ", options.fps, " must be within (0, 120]"));
  }
  const bool want_mp4 = absl::EndsWithIgnoreCase(out_path, ".mp4");
  if (!want_mp4 && !absl::EndsWithIgnoreCase(out_path, ".gif")) {
    return absl::InvalidArgumentError(
        absl::StrCat("preview path ", out_path, " must end in .mp4 or .gif"));
  }
  ASSIGN_OR_RETURN(PreviewRenderer renderer,
                   PreviewRenderer::Create(joints, num_frames, options.view));
  PreviewResult result;
  result.frames = OutputFrames(num_frames, options);
  result.path = out_path;
  if (want_mp4 && FindExecutable(options.ffmpeg).empty()) {
    result.path = absl::StrCat(out_path.substr(0, out_path.size() - 4), ".gif");
    result.note = absl::StrCat("ffmpeg not found; wrote an animated GIF without sound instead");
  }
  result.is_video = absl::EndsWithIgnoreCase(result.path, ".mp4");
  if (result.is_video) {
    RETURN_IF_ERROR(WriteMp4(renderer, result.path, options, result.frames));
  } else {
    RETURN_IF_ERROR(WriteGif(renderer, result.path, options, result.frames));
  }
  return result;
}

}  // namespace bailando::render
