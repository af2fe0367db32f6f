// Writes the fuzzer's seed corpus: short valid inputs for every container/codec the decoder
// reads (WAV PCM/float, FLAC, OGG Vorbis, Opus, MP3), each prefixed with the fuzzer's mode byte,
// plus a raw-float seed. Usage: make_seed_corpus DIR
#include <sndfile.h>

#include "core/common/file_io.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

// Encodes a two-tone signal with libsndfile into a temporary file and returns its bytes.
std::vector<uint8_t> Encode(int format, int rate, int channels, double seconds,
                            const std::string& tmp) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  if (!sf_format_check(&info)) return {};
  SNDFILE* f = sf_open(tmp.c_str(), SFM_WRITE, &info);
  if (!f) return {};
  const int frames = static_cast<int>(rate * seconds);
  std::vector<float> x(static_cast<size_t>(frames) * channels);
  for (int i = 0; i < frames; ++i) {
    for (int c = 0; c < channels; ++c) {
      x[static_cast<size_t>(i) * channels + c] = static_cast<float>(
          0.3 * std::sin(2 * M_PI * (220.0 * (c + 1)) * i / rate) + 0.2 * ((i / 400) % 2));
    }
  }
  sf_writef_float(f, x.data(), frames);
  sf_close(f);
  const std::string bytes = bailando::ReadFile(tmp).value_or("");
  std::remove(tmp.c_str());
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

bool Write(const std::string& path, uint8_t mode, const std::vector<uint8_t>& body) {
  std::string bytes(1, static_cast<char>(mode));
  bytes.append(body.begin(), body.end());
  return bailando::WriteFileAtomically(path, bytes).ok();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const std::string tmp = dir + "/.seed_tmp";
  struct Seed {
    const char* name;
    int format, rate, channels;
    double seconds;
  };
  const Seed seeds[] = {
      {"wav_pcm16_mono_8k", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 8000, 1, 0.6},
      {"wav_pcm24_stereo_22k", SF_FORMAT_WAV | SF_FORMAT_PCM_24, 22050, 2, 0.2},
      {"wav_float_stereo_4k", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 3840, 2, 0.5},
      {"wav_u8_mono_11k", SF_FORMAT_WAV | SF_FORMAT_PCM_U8, 11025, 1, 0.5},
      {"flac_mono_16k", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 16000, 1, 0.5},
      {"ogg_vorbis_mono_8k", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 8000, 1, 0.8},
      {"opus_mono_8k", SF_FORMAT_OGG | SF_FORMAT_OPUS, 8000, 1, 0.6},
      {"mp3_mono_8k", SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III, 8000, 1, 0.8},
      {"aiff_pcm16_mono_8k", SF_FORMAT_AIFF | SF_FORMAT_PCM_16, 8000, 1, 0.3},
  };
  int written = 0;
  for (const Seed& s : seeds) {
    const std::vector<uint8_t> bytes = Encode(s.format, s.rate, s.channels, s.seconds, tmp);
    if (bytes.empty()) {
      std::fprintf(stderr, "make_seed_corpus: skipping %s (libsndfile cannot encode it here)\n",
                   s.name);
      continue;
    }
    written += Write(dir + "/" + s.name + "_7_5fps", 0, bytes);
    written += Write(dir + "/" + s.name + "_60fps", 1, bytes);
  }
  // Raw float32 samples for the DSP path: 0.5 s of a tone at 3840 Hz.
  std::vector<float> raw(1920);
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<float>(0.4 * std::sin(0.3 * i));
  const auto* p = reinterpret_cast<const uint8_t*>(raw.data());
  written +=
      Write(dir + "/raw_float_7_5fps", 2, std::vector<uint8_t>(p, p + raw.size() * sizeof(float)));
  std::printf("make_seed_corpus: %d seeds in %s\n", written, dir.c_str());
  return written > 0 ? 0 : 1;
}
