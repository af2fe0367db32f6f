// libsndfile decoding (path or memory via sf_open_virtual), downmix and input validation.
#include <sys/stat.h>

#include <sndfile.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/audio/audio_decoder.h"
#include "core/audio/downmix.h"
#include "core/audio/music_features.h"
#include "core/common/status_macros.h"

namespace bailando {
namespace {

using audio::kMaxInputChannels;
using audio::kMaxInputSampleRate;
using audio::kMinInputSampleRate;

struct SndfileCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
using SndfileHandle = std::unique_ptr<SNDFILE, SndfileCloser>;

// A read-only memory file for sf_open_virtual.
struct MemoryFile {
  const uint8_t* data;
  sf_count_t size;
  sf_count_t pos;
};

sf_count_t MemLength(void* user) { return static_cast<MemoryFile*>(user)->size; }

sf_count_t MemSeek(sf_count_t offset, int whence, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  sf_count_t base = 0;
  switch (whence) {
    case SEEK_SET:
      base = 0;
      break;
    case SEEK_CUR:
      base = m->pos;
      break;
    case SEEK_END:
      base = m->size;
      break;
    default:
      return -1;
  }
  // Overflow-safe: offsets come from file headers and may be anything.
  if ((offset > 0 && base > m->size - offset) || base + offset < 0) return -1;
  m->pos = base + offset;
  return m->pos;
}

sf_count_t MemRead(void* ptr, sf_count_t count, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  if (count <= 0 || m->pos >= m->size) return 0;
  const sf_count_t n = std::min(count, m->size - m->pos);
  std::memcpy(ptr, m->data + m->pos, static_cast<size_t>(n));
  m->pos += n;
  return n;
}

sf_count_t MemWrite(const void*, sf_count_t, void*) { return 0; }
sf_count_t MemTell(void* user) { return static_cast<MemoryFile*>(user)->pos; }

// Reads every frame and hands the mono mix to the sink in blocks.
absl::Status ReadAll(SNDFILE* file, const SF_INFO& info, const AudioLimits& limits,
                     const std::string& what, audio::DecodeSink* sink) {
  if (info.channels < 1 || info.channels > kMaxInputChannels) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported channel count ",
                                                   info.channels, " (1..", kMaxInputChannels, ")"));
  }
  if (info.samplerate < kMinInputSampleRate || info.samplerate > kMaxInputSampleRate) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": sample rate ", info.samplerate,
                                                   " Hz is outside ", kMinInputSampleRate, "..",
                                                   kMaxInputSampleRate, " Hz"));
  }
  const double max_frames_d = std::floor(limits.max_duration_seconds * info.samplerate);
  const sf_count_t max_frames = static_cast<sf_count_t>(std::min(max_frames_d, 9.0e15));
  const bool frames_known = info.frames >= 0 && info.frames != SF_COUNT_MAX;
  if (frames_known && info.frames > max_frames) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %.1f s of audio exceeds the %.1f s limit", what,
        static_cast<double>(info.frames) / info.samplerate, limits.max_duration_seconds));
  }
  // Frames beyond which the decoded samples (all channels) pass max_decoded_samples.
  const sf_count_t max_frames_by_samples = limits.max_decoded_samples / info.channels;
  if (frames_known && info.frames > max_frames_by_samples) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %d decoded samples (%d Hz x %d channels x %.1f s) exceed the limit of %d "
        "(max_decoded_samples); refused before decoding",
        what, static_cast<int64_t>(info.frames) * info.channels, info.samplerate, info.channels,
        static_cast<double>(info.frames) / info.samplerate, limits.max_decoded_samples));
  }
  RETURN_IF_ERROR(sink->Begin(info.samplerate, info.channels, frames_known ? info.frames : -1));

  constexpr sf_count_t kBlockFrames = 1 << 14;
  const int channels = info.channels;
  std::vector<float> block(static_cast<size_t>(kBlockFrames) * channels), mono(kBlockFrames);
  sf_count_t total = 0;
  while (true) {
    const sf_count_t got = sf_readf_float(file, block.data(), kBlockFrames);
    if (got <= 0) break;
    if (total + got > max_frames) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: audio exceeds the %.1f s limit", what, limits.max_duration_seconds));
    }
    if (total + got > max_frames_by_samples) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: the decoded samples (%d Hz x %d channels) passed the limit of %d "
                          "(max_decoded_samples) while decoding",
                          what, info.samplerate, info.channels, limits.max_decoded_samples));
    }
    const float* in = block.data();
    for (sf_count_t i = 0; i < got; ++i, in += channels) {
      const float v = audio::DownmixFrame(in, channels);
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s: sample %d (%.3f s) is not finite", what, total + i,
                            static_cast<double>(total + i) / info.samplerate));
      }
      mono[i] = v;
    }
    RETURN_IF_ERROR(sink->Block(absl::MakeConstSpan(mono.data(), static_cast<size_t>(got))));
    total += got;
    if (got < kBlockFrames) break;
  }
  if (const int err = sf_error(file); err != SF_ERR_NO_ERROR) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": decoding failed after ", total, " frames: ", sf_error_number(err)));
  }
  if (total == 0)
    return absl::InvalidArgumentError(absl::StrCat(what, ": the file holds no audio frames"));
  return absl::OkStatus();
}

// Collects the whole mono signal (DecodeAudioFile / DecodeAudioBytes).
class CollectingSink : public audio::DecodeSink {
 public:
  absl::Status Begin(double sample_rate, int channels, int64_t frames_hint) override {
    audio_.sample_rate = sample_rate;
    audio_.channels = channels;
    if (frames_hint > 0) audio_.samples.reserve(static_cast<size_t>(frames_hint));
    return absl::OkStatus();
  }
  absl::Status Block(absl::Span<const float> mono) override {
    audio_.samples.insert(audio_.samples.end(), mono.begin(), mono.end());
    return absl::OkStatus();
  }
  DecodedAudio Take() { return std::move(audio_); }

 private:
  DecodedAudio audio_;
};

}  // namespace

namespace audio {

absl::Status DecodeAudioFileTo(const std::string& path, const AudioLimits& limits,
                               DecodeSink* sink) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) {
    return absl::NotFoundError(absl::StrCat("cannot open '", path, "': ", std::strerror(errno)));
  }
  if (!S_ISREG(st.st_mode))
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' is not a regular file"));
  if (st.st_size == 0) return absl::InvalidArgumentError(absl::StrCat("'", path, "' is empty"));
  if (st.st_size > limits.max_input_bytes) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' is ", st.st_size,
                                                   " bytes, over the ", limits.max_input_bytes,
                                                   "-byte limit"));
  }
  SF_INFO info{};
  SndfileHandle file(sf_open(path.c_str(), SFM_READ, &info));
  if (!file) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot decode '", path, "': ", sf_strerror(nullptr)));
  }
  return ReadAll(file.get(), info, limits, absl::StrCat("'", path, "'"), sink);
}

absl::Status DecodeAudioBytesTo(absl::Span<const uint8_t> bytes, const AudioLimits& limits,
                                DecodeSink* sink) {
  if (bytes.empty()) return absl::InvalidArgumentError("audio input is empty (0 bytes)");
  if (static_cast<int64_t>(bytes.size()) > limits.max_input_bytes) {
    return absl::InvalidArgumentError(absl::StrCat("audio input is ", bytes.size(),
                                                   " bytes, over the ", limits.max_input_bytes,
                                                   "-byte limit"));
  }
  MemoryFile memory{bytes.data(), static_cast<sf_count_t>(bytes.size()), 0};
  SF_VIRTUAL_IO io{MemLength, MemSeek, MemRead, MemWrite, MemTell};
  SF_INFO info{};
  SndfileHandle file(sf_open_virtual(&io, SFM_READ, &info, &memory));
  if (!file) {
    return absl::InvalidArgumentError(absl::StrCat("cannot decode the audio input (", bytes.size(),
                                                   " bytes): ", sf_strerror(nullptr)));
  }
  return ReadAll(file.get(), info, limits, "audio input", sink);
}

}  // namespace audio

absl::StatusOr<DecodedAudio> DecodeAudioFile(const std::string& path, const AudioLimits& limits) {
  CollectingSink sink;
  RETURN_IF_ERROR(audio::DecodeAudioFileTo(path, limits, &sink));
  return sink.Take();
}

absl::StatusOr<DecodedAudio> DecodeAudioBytes(absl::Span<const uint8_t> bytes,
                                              const AudioLimits& limits) {
  CollectingSink sink;
  RETURN_IF_ERROR(audio::DecodeAudioBytesTo(bytes, limits, &sink));
  return sink.Take();
}

}  // namespace bailando
