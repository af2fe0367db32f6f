// ffmpeg as a child process (posix_spawnp). Frames go through a socketpair instead of a pipe so
// that writes use send(MSG_NOSIGNAL): if ffmpeg dies early we get EPIPE, not a SIGPIPE that would
// kill the caller.
#include "core/render/video_writer.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/common/file_io.h"

extern char** environ;

namespace bailando::render {

std::string FindExecutable(const std::string& name) {
  if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : "";
  const char* path = std::getenv("PATH");
  for (absl::string_view dir : absl::StrSplit(path ? path : "/usr/bin:/bin", ':')) {
    if (dir.empty()) continue;
    std::string candidate = absl::StrCat(dir, "/", name);
    struct stat info;
    if (stat(candidate.c_str(), &info) == 0 && S_ISREG(info.st_mode) &&
        access(candidate.c_str(), X_OK) == 0) {
      return candidate;
    }
  }
  return "";
}

VideoWriter::VideoWriter(int fd, int pid, std::string path, std::string log_path,
                         const VideoOptions& options)
    : fd_(fd),
      pid_(pid),
      path_(std::move(path)),
      log_path_(std::move(log_path)),
      options_(options) {}

VideoWriter::~VideoWriter() {
  if (fd_ >= 0) close(fd_);
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int status;
    waitpid(pid_, &status, 0);
  }
  if (!log_path_.empty()) unlink(log_path_.c_str());
}

absl::StatusOr<std::unique_ptr<VideoWriter>> VideoWriter::Start(const std::string& path,
                                                                const VideoOptions& options) {
  if (options.width < 2 || options.height < 2 || options.width % 2 || options.height % 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("video size ", options.width, "x", options.height, " must be even"));
  }
  if (!(options.fps > 0 && options.fps <= 240)) {
    return absl::InvalidArgumentError(
        absl::StrCat("video fps ", options.fps, " must be within (0, 240]"));
  }
  if (FindExecutable(options.ffmpeg).empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat("'", options.ffmpeg, "' is not installed or not on PATH"));
  }
  std::vector<std::string> argv = {options.ffmpeg, "-hide_banner",
                                   "-loglevel",    "error",
                                   "-nostdin",     "-y",
                                   "-f",           "rawvideo",
                                   "-pix_fmt",     "rgb24",
                                   "-video_size",  absl::StrCat(options.width, "x", options.height),
                                   "-framerate",   absl::StrFormat("%.6g", options.fps),
                                   "-i",           "pipe:0"};
  if (!options.audio_path.empty()) {
    argv.insert(argv.end(), {"-i", options.audio_path, "-map", "0:v:0", "-map", "1:a:0", "-c:a",
                             "aac", "-b:a", "128k", "-shortest"});
  }
  argv.insert(argv.end(), {"-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt",
                           "yuv420p", "-movflags", "+faststart", path});
  // -nostdin stops ffmpeg reading keyboard commands; the frames still arrive on pipe:0.

  int sockets[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sockets) != 0) {
    return absl::InternalError(absl::StrCat("socketpair: ", std::strerror(errno)));
  }
  // ffmpeg's messages go to a temporary file, read back if it fails.
  std::string log_path = absl::StrCat(path, ".ffmpeg-XXXXXX");
  std::vector<char> log_template(log_path.begin(), log_path.end());
  log_template.push_back('\0');
  const int log_fd = mkostemp(log_template.data(), O_CLOEXEC);
  if (log_fd < 0) {
    close(sockets[0]);
    close(sockets[1]);
    return absl::UnavailableError(
        absl::StrCat("cannot create a log file beside ", path, ": ", std::strerror(errno)));
  }
  log_path = log_template.data();

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, sockets[1], STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, log_fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, log_fd, STDERR_FILENO);
  std::vector<char*> c_argv;
  for (std::string& a : argv) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  pid_t pid = -1;
  const int spawn_error =
      posix_spawnp(&pid, options.ffmpeg.c_str(), &actions, nullptr, c_argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(sockets[1]);
  close(log_fd);
  if (spawn_error != 0) {
    close(sockets[0]);
    unlink(log_path.c_str());
    return absl::UnavailableError(
        absl::StrCat("cannot start ", options.ffmpeg, ": ", std::strerror(spawn_error)));
  }
  return std::unique_ptr<VideoWriter>(new VideoWriter(sockets[0], pid, path, log_path, options));
}

std::string VideoWriter::ReadLog() const {
  std::string log = ReadFile(log_path_).value_or("");
  while (!log.empty() && (log.back() == '\n' || log.back() == '\r')) log.pop_back();
  return log.empty() ? "(no message)" : log;
}

absl::Status VideoWriter::AddFrame(const RgbImage& frame) {
  if (fd_ < 0) return absl::FailedPreconditionError(absl::StrCat(path_, " is already finished"));
  if (frame.width != options_.width || frame.height != options_.height) {
    return absl::InvalidArgumentError(absl::StrCat("frame is ", frame.width, "x", frame.height,
                                                   ", the video is ", options_.width, "x",
                                                   options_.height));
  }
  const uint8_t* data = frame.pixels.data();
  size_t left = frame.pixels.size();
  while (left > 0) {
    const ssize_t sent = send(fd_, data, left, MSG_NOSIGNAL);
    if (sent < 0) {
      if (errno == EINTR) continue;
      return absl::UnavailableError(
          absl::StrCat("ffmpeg stopped reading frames for ", path_, ": ", ReadLog()));
    }
    data += sent;
    left -= static_cast<size_t>(sent);
  }
  return absl::OkStatus();
}

absl::Status VideoWriter::Finish() {
  if (fd_ < 0) return absl::FailedPreconditionError(absl::StrCat(path_, " is already finished"));
  close(fd_);
  fd_ = -1;
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0) {
    if (errno != EINTR) return absl::InternalError(absl::StrCat("waitpid: ", std::strerror(errno)));
  }
  pid_ = -1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return absl::UnknownError(absl::StrCat("ffmpeg failed writing ", path_, ": ", ReadLog()));
  }
  return absl::OkStatus();
}

}  // namespace bailando::render
