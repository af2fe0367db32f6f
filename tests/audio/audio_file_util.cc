// libsndfile writer for the decoder tests.
#include "tests/audio/audio_file_util.h"

#include <sndfile.h>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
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
  absl::StatusOr<std::string> bytes = ReadFile(path);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  if (!bytes.ok()) return {};
  return std::vector<uint8_t>(bytes->begin(), bytes->end());
}

}  // namespace bailando::audio::testing
