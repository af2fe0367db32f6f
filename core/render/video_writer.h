// Writes RGB frames to an MP4 (H.264, with an optional audio track muxed in as AAC) by piping raw
// frames into Debian's `ffmpeg` executable: no library dependency, and nothing when ffmpeg is
// absent.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "core/render/rgb_image.h"

namespace bailando::render {

// Looks `ffmpeg` up on PATH (as posix_spawnp would); empty when absent.
std::string FindExecutable(const std::string& name);

struct VideoOptions {
  int width = 480, height = 480;  // even
  double fps = 30;
  std::string audio_path;  // muxed in when set; the output stops with the shorter stream
  std::string ffmpeg = "ffmpeg";
};

class VideoWriter {
 public:
  static absl::StatusOr<std::unique_ptr<VideoWriter>> Start(const std::string& path,
                                                            const VideoOptions& options);
  ~VideoWriter();  // kills and reaps ffmpeg if Finish was not called

  absl::Status AddFrame(const RgbImage& frame);
  // Closes the pipe, waits for ffmpeg; fails with ffmpeg's own message if it did.
  absl::Status Finish();

 private:
  VideoWriter(int fd, int pid, std::string path, std::string log_path, const VideoOptions& options);
  std::string ReadLog() const;

  int fd_;   // our end of the socket ffmpeg reads its stdin from
  int pid_;  // ffmpeg's process id, -1 once reaped
  std::string path_, log_path_;
  VideoOptions options_;
};

}  // namespace bailando::render
