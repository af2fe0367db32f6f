// Writes a watchable preview of a joint sequence: an MP4 with the music (through ffmpeg) or, when
// a GIF is asked for or ffmpeg is missing, an animated GIF from the project's own encoder.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/render/preview_renderer.h"

namespace bailando::render {

struct PreviewFileOptions {
  PreviewOptions view;
  double fps = 30;         // output frame rate; frames are sampled from the joints (nearest)
  double joints_fps = 60;  // rate of the input sequence
  std::string audio_path;  // MP4 only: muxed in
  std::string ffmpeg = "ffmpeg";
};

struct PreviewResult {
  std::string path;       // what was written (the .gif beside the requested .mp4 after a fallback)
  bool is_video = false;  // MP4 (true) or GIF
  int frames = 0;
  std::string note;  // why a fallback happened, empty otherwise
};

// joints: (num_frames, 24, 3) world metres. out_path ends in .mp4 or .gif.
absl::StatusOr<PreviewResult> WritePreview(absl::Span<const float> joints, int num_frames,
                                           const std::string& out_path,
                                           const PreviewFileOptions& options);

}  // namespace bailando::render
