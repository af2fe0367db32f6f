// Bad input gets a clear InvalidArgument (or NotFound) and never a crash or hang: empty and random
// bytes, truncated headers, zero-length and too-short audio, non-finite and absurd samples,
// absurd sample rates, too many channels, and input over the configured limits.
#include <sndfile.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "core/audio/music_features.h"
#include "gtest/gtest.h"
#include "tests/audio/audio_file_util.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

using audio::testing::ReadBytes;
using audio::testing::WriteAudioFile;
using bailando::testing::TempDir;

// Bytes of a WAV file holding `interleaved` (float32 samples unless `format` says otherwise).
std::vector<uint8_t> WavBytes(const std::vector<float>& interleaved, int channels, int rate,
                              int format = SF_FORMAT_WAV | SF_FORMAT_FLOAT) {
  TempDir dir("bad-input");
  const std::string path = dir.File("bad_input.wav");
  EXPECT_OK(WriteAudioFile(path, interleaved, channels, rate, format));
  return ReadBytes(path);
}

std::vector<float> Tone(int frames, int rate) {
  std::vector<float> x(frames);
  for (int i = 0; i < frames; ++i)
    x[i] = static_cast<float>(0.3 * std::sin(2 * M_PI * 330 * i / rate));
  return x;
}

// The call fails with InvalidArgument and a message containing `needle`.
void ExpectRejected(const absl::Status& status, const std::string& needle) {
  EXPECT_THAT(status, bailando::testing::StatusIs(absl::StatusCode::kInvalidArgument,
                                                  ::testing::HasSubstr(needle)));
}

TEST(BadInputTest, EmptyBytes) {
  ExpectRejected(DecodeAudioBytes({}).status(), "empty");
  ExpectRejected(ExtractFeaturesFromBytes({}, FeatureProfile::k7_5Fps).status(), "empty");
}

TEST(BadInputTest, RandomBytes) {
  std::mt19937 rng(5);
  for (size_t n : {1u, 3u, 44u, 1000u, 1u << 20}) {
    std::vector<uint8_t> bytes(n);
    for (auto& b : bytes) b = static_cast<uint8_t>(rng());
    ExpectRejected(ExtractFeaturesFromBytes(bytes, FeatureProfile::k7_5Fps).status(), "decode");
  }
}

TEST(BadInputTest, TruncatedHeaders) {
  const std::vector<uint8_t> wav = WavBytes(Tone(8000, 8000), 1, 8000);
  for (size_t keep : {4u, 12u, 20u, 36u}) {
    const std::vector<uint8_t> cut(wav.begin(), wav.begin() + keep);
    EXPECT_TRUE(absl::IsInvalidArgument(DecodeAudioBytes(cut).status())) << keep;
  }
  // A complete header with its data cut short decodes the frames that are there.
  const std::vector<uint8_t> cut(wav.begin(), wav.begin() + wav.size() / 2);
  auto partial = DecodeAudioBytes(cut);
  if (partial.ok()) {
    EXPECT_LT(partial->samples.size(), 8000u);
  } else {
    EXPECT_TRUE(absl::IsInvalidArgument(partial.status())) << partial.status();
  }
}

TEST(BadInputTest, ZeroLengthAudio) {
  ExpectRejected(DecodeAudioBytes(WavBytes({}, 1, 44100)).status(), "no audio frames");
}

TEST(BadInputTest, TooShortForTheFeatures) {
  // 1023 samples at the profile rate is one short of T = 3 frames (what delta(width=3) needs).
  ExpectRejected(ExtractFeatures(std::vector<float>(1023, 0.1f), FeatureProfile::k7_5Fps).status(),
                 "too short");
  ExpectRejected(ExtractFeatures(std::vector<float>(100, 0.1f), FeatureProfile::k60Fps).status(),
                 "too short");
  // 0.1 s at 44.1 kHz becomes 384 samples at 3840 Hz.
  ExpectRejected(
      ExtractFeaturesFromBytes(WavBytes(Tone(4410, 44100), 1, 44100), FeatureProfile::k7_5Fps)
          .status(),
      "too short");
  // The shortest valid input works at both profiles (7 CQT octaves of a 1024-sample signal at
  // 60 fps leave 16 samples in the lowest one).
  for (FeatureProfile p : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    auto minimal = ExtractFeatures(Tone(1024, static_cast<int>(ProfileSampleRate(p))), p);
    ASSERT_TRUE(minimal.ok()) << minimal.status();
    EXPECT_EQ(minimal->num_frames, 3);
    EXPECT_EQ(minimal->features.size(), 3u * kMusicFeatureDim);
    for (double v : minimal->features) ASSERT_TRUE(std::isfinite(v));
  }
}

TEST(BadInputTest, NonFiniteSamples) {
  for (float bad : {NAN, INFINITY, -INFINITY}) {
    std::vector<float> x = Tone(20000, 44100);
    x[12345] = bad;
    ExpectRejected(DecodeAudioBytes(WavBytes(x, 1, 44100)).status(), "not finite");
    std::vector<float> signal = Tone(5000, 3840);
    signal[4000] = bad;
    ExpectRejected(ExtractFeatures(signal, FeatureProfile::k7_5Fps).status(), "not finite");
  }
}

TEST(BadInputTest, AbsurdSampleValues) {
  std::vector<float> signal = Tone(5000, 3840);
  signal[10] = 1e20f;
  ExpectRejected(ExtractFeatures(signal, FeatureProfile::k7_5Fps).status(), "beyond");
}

// Patches the sample rate (and byte rate) fields of a canonical 44-byte-header WAV.
std::vector<uint8_t> WithSampleRate(std::vector<uint8_t> wav, uint32_t rate, int block_align) {
  const uint32_t byte_rate = rate * block_align;
  std::memcpy(wav.data() + 24, &rate, 4);
  std::memcpy(wav.data() + 28, &byte_rate, 4);
  return wav;
}

TEST(BadInputTest, AbsurdSampleRates) {
  const std::vector<uint8_t> wav =
      WavBytes(Tone(8000, 8000), 1, 8000, SF_FORMAT_WAV | SF_FORMAT_PCM_16);
  ASSERT_EQ(std::memcmp(wav.data() + 36, "data", 4), 0) << "expected a canonical header";
  for (uint32_t rate : {1u, 999u, 800000u, 96000000u}) {
    const absl::Status st = DecodeAudioBytes(WithSampleRate(wav, rate, 2)).status();
    EXPECT_TRUE(absl::IsInvalidArgument(st)) << rate << ": " << st;
  }
  EXPECT_TRUE(DecodeAudioBytes(WithSampleRate(wav, 1000, 2)).ok());
}

TEST(BadInputTest, TooManyChannels) {
  const int channels = 65;
  std::vector<float> x(channels * 100, 0.1f);
  const absl::Status st = DecodeAudioBytes(WavBytes(x, channels, 8000)).status();
  EXPECT_TRUE(absl::IsInvalidArgument(st)) << st;
}

TEST(BadInputTest, OverTheDurationLimit) {
  AudioLimits limits;
  limits.max_duration_seconds = 2.0;
  const std::vector<uint8_t> wav = WavBytes(Tone(3 * 8000, 8000), 1, 8000);
  ExpectRejected(DecodeAudioBytes(wav, limits).status(), "limit");
  ExpectRejected(ExtractFeaturesFromBytes(wav, FeatureProfile::k7_5Fps, limits).status(), "limit");
  ExpectRejected(ExtractFeatures(Tone(3 * 3840, 3840), FeatureProfile::k7_5Fps, limits).status(),
                 "limit");
  limits.max_duration_seconds = 3.5;
  EXPECT_TRUE(DecodeAudioBytes(wav, limits).ok());
}

// Decoding cost is bounded by samples (rate x channels x seconds), not bytes: compressed silence
// is tiny. The header's length is checked before any sample is decoded.
TEST(BadInputTest, OverTheDecodedSampleLimit) {
  const int channels = 8, rate = 8000;
  const std::vector<float> x(static_cast<size_t>(channels) * rate, 0.0f);  // 1 s of silence
  const std::vector<uint8_t> wav = WavBytes(x, channels, rate);
  AudioLimits limits;
  limits.max_decoded_samples = channels * rate - 1;
  ExpectRejected(DecodeAudioBytes(wav, limits).status(),
                 "64000 decoded samples (8000 Hz x 8 channels x 1.0 s) exceed the limit of 63999 "
                 "(max_decoded_samples); refused before decoding");
  ExpectRejected(ExtractFeaturesFromBytes(wav, FeatureProfile::k7_5Fps, limits).status(),
                 "max_decoded_samples");
  limits.max_decoded_samples = channels * rate;
  EXPECT_TRUE(DecodeAudioBytes(wav, limits).ok());
  EXPECT_EQ(AudioLimits{}.max_decoded_samples, 600 * 48000 * 2);
}

TEST(BadInputTest, OverTheByteLimit) {
  AudioLimits limits;
  limits.max_input_bytes = 1000;
  const std::vector<uint8_t> wav = WavBytes(Tone(8000, 8000), 1, 8000);
  ExpectRejected(DecodeAudioBytes(wav, limits).status(), "byte limit");
  TempDir dir("bad-input");
  const std::string path = dir.File("too_big.wav");
  ASSERT_OK(WriteAudioFile(path, Tone(8000, 8000), 1, 8000, SF_FORMAT_WAV | SF_FORMAT_FLOAT));
  ExpectRejected(DecodeAudioFile(path, limits).status(), "byte limit");
}

TEST(BadInputTest, MissingFileAndDirectory) {
  EXPECT_TRUE(absl::IsNotFound(DecodeAudioFile("/nonexistent/clip.wav").status()));
  EXPECT_TRUE(absl::IsInvalidArgument(DecodeAudioFile("/tmp").status()));
}

TEST(BadInputTest, SilenceAndExtremesAreValidInput) {
  // Digital silence, DC and a full-scale square wave are unusual but legal audio.
  std::vector<float> square(20000);
  for (size_t i = 0; i < square.size(); ++i) square[i] = (i / 50) % 2 ? 1.0f : -1.0f;
  for (const std::vector<float>& x :
       {std::vector<float>(20000, 0.0f), std::vector<float>(20000, 0.5f), square}) {
    for (FeatureProfile p : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
      auto f = ExtractFeatures(x, p);
      ASSERT_TRUE(f.ok()) << f.status();
      for (double v : f->features) ASSERT_TRUE(std::isfinite(v));
    }
  }
}

}  // namespace
}  // namespace bailando
