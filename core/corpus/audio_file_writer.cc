// libsndfile writer with an RAII handle.
#include "core/corpus/audio_file_writer.h"

#include <sndfile.h>

#include <memory>

#include "absl/strings/str_cat.h"

namespace bailando::corpus {
namespace {

struct SndfileCloser {
  void operator()(SNDFILE* file) const { sf_close(file); }
};

int SndfileFormat(AudioEncoding encoding) {
  switch (encoding) {
    case AudioEncoding::kFlac16:
      return SF_FORMAT_FLAC | SF_FORMAT_PCM_16;
    case AudioEncoding::kFlac24:
      return SF_FORMAT_FLAC | SF_FORMAT_PCM_24;
    case AudioEncoding::kWavPcm16:
      return SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    case AudioEncoding::kWavFloat:
      return SF_FORMAT_WAV | SF_FORMAT_FLOAT;
  }
  return 0;
}

}  // namespace

const char* AudioEncodingName(AudioEncoding encoding) {
  switch (encoding) {
    case AudioEncoding::kFlac16:
      return "flac16";
    case AudioEncoding::kFlac24:
      return "flac24";
    case AudioEncoding::kWavPcm16:
      return "wav16";
    case AudioEncoding::kWavFloat:
      return "wavf32";
  }
  return "?";
}

const char* AudioEncodingExtension(AudioEncoding encoding) {
  return encoding == AudioEncoding::kFlac16 || encoding == AudioEncoding::kFlac24 ? "flac" : "wav";
}

absl::Status WriteAudioFile(const std::string& path, absl::Span<const float> samples, int channels,
                            int sample_rate, AudioEncoding encoding) {
  if (channels < 1 || samples.size() % channels != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(samples.size(), " samples do not divide into ", channels, " channels"));
  }
  SF_INFO info{};
  info.samplerate = sample_rate;
  info.channels = channels;
  info.format = SndfileFormat(encoding);
  if (!sf_format_check(&info)) {
    return absl::InvalidArgumentError(absl::StrCat("libsndfile cannot write ",
                                                   AudioEncodingName(encoding), " at ", sample_rate,
                                                   " Hz x ", channels));
  }
  std::unique_ptr<SNDFILE, SndfileCloser> file(sf_open(path.c_str(), SFM_WRITE, &info));
  if (!file) {
    return absl::UnavailableError(absl::StrCat("cannot create ", path, ": ", sf_strerror(nullptr)));
  }
  // Clip instead of wrapping when converting float to integer PCM.
  sf_command(file.get(), SFC_SET_CLIPPING, nullptr, SF_TRUE);
  // The PEAK chunk of float WAVs carries a time stamp, which would make the bytes differ per run.
  sf_command(file.get(), SFC_SET_ADD_PEAK_CHUNK, nullptr, SF_FALSE);
  const sf_count_t frames = static_cast<sf_count_t>(samples.size() / channels);
  if (sf_writef_float(file.get(), samples.data(), frames) != frames) {
    return absl::DataLossError(
        absl::StrCat("short write to ", path, ": ", sf_strerror(file.get())));
  }
  if (sf_close(file.release()) != 0) {
    return absl::DataLossError(absl::StrCat("closing ", path, " failed"));
  }
  return absl::OkStatus();
}

}  // namespace bailando::corpus
