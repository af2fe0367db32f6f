// libsndfile writer for the decoder tests.
#include "tests/audio/audio_file_util.h"

#include <sndfile.h>
#include <unistd.h>

#include <fstream>
#include <iterator>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace bailando::audio::testing {

absl::Status WriteAudioFile(const std::string& path, const std::vector<float>& interleaved,
                            int channels, int sample_rate, int format) {
  SF_INFO info{};
  info.samplerate = sample_rate;
  info.channels = channels;
  info.format = format;
  if (!sf_format_check(&info))
    return absl::InvalidArgumentError(absl::StrCat("libsndfile cannot write format ", format));
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) return absl::InternalError(absl::StrCat("sf_open(", path, "): ", sf_strerror(nullptr)));
  const sf_count_t frames = static_cast<sf_count_t>(interleaved.size()) / channels;
  const sf_count_t written = sf_writef_float(f, interleaved.data(), frames);
  sf_close(f);
  if (written != frames)
    return absl::InternalError(absl::StrCat("wrote ", written, " of ", frames, " frames"));
  return absl::OkStatus();
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::string TempPath(const std::string& name) {
  return absl::StrCat(::testing::TempDir(), "/bailando_audio_", getpid(), "_", name);
}

}  // namespace bailando::audio::testing
