// Decoding + the essentia-equivalent resampler on the reference clips against the reference
// signals (tests/data: audio.npy, or its SHA-256 at 60 fps) for both profiles, decoding from
// memory, the codecs and channel layouts libsndfile reads, and the resampler's chunking quirk.
#include <sndfile.h>

#include <cmath>
#include <numeric>
#include <string>

#include "core/audio/audio_loader.h"
#include "core/audio/music_features.h"
#include "core/audio/resampler.h"
#include "gtest/gtest.h"
#include "tests/audio/audio_file_util.h"
#include "tests/audio/reference_data.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

using audio::testing::ReadBytes;
using audio::testing::ReferenceAudioPath;
using audio::testing::ReferenceClip;
using audio::testing::ReferenceClips;
using audio::testing::Sha256Hex;
using audio::testing::WriteAudioFile;
using bailando::testing::TempDir;

struct Case {
  FeatureProfile profile;
  std::string clip;
};

class ReferenceFrontEndTest : public ::testing::TestWithParam<Case> {};

TEST_P(ReferenceFrontEndTest, DecodeAndResampleIsBitExact) {
  const Case& c = GetParam();
  const bool sixty = c.profile == FeatureProfile::k60Fps;
  ASSERT_OK_AND_ASSIGN(const ReferenceClip reference, ReferenceClip::Load(c.profile, c.clip));
  ASSERT_OK_AND_ASSIGN(const DecodedAudio decoded, DecodeAudioFile(ReferenceAudioPath(c.clip)));
  ASSERT_OK_AND_ASSIGN(
      const std::vector<float> signal,
      ResampleLikeEssentia(decoded.samples, decoded.sample_rate, ProfileSampleRate(c.profile)));
  ASSERT_EQ(static_cast<int64_t>(signal.size()), reference.meta()["N"].get<int64_t>());
  // The hash covers every sample; where the signal itself is stored, also say how far off it is.
  const std::string digest = Sha256Hex(absl::MakeConstSpan(
      reinterpret_cast<const uint8_t*>(signal.data()), signal.size() * sizeof(float)));
  EXPECT_EQ(digest, reference.meta()["audio_sha256"].get<std::string>());
  if (reference.Stores("audio")) {
    ASSERT_OK_AND_ASSIGN(const NpyArray stored, reference.Array("audio"));
    const std::vector<float> expected = stored.ToFloat();
    ASSERT_EQ(signal.size(), expected.size());
    size_t mismatches = 0;
    double max_err = 0;
    for (size_t i = 0; i < expected.size(); ++i) {
      mismatches += signal[i] != expected[i];
      max_err = std::max(max_err, std::fabs(static_cast<double>(signal[i]) - expected[i]));
    }
    std::printf(
        "agreement %-5s %-22s %-18s max_abs_err %.3g (%zu of %zu samples differ; "
        "tolerance: bit-exact)\n",
        sixty ? "60" : "7.5", c.clip.c_str(), "audio (decode+SRC)", max_err, mismatches,
        expected.size());
    EXPECT_EQ(mismatches, 0u) << "max |error| " << max_err;
  } else {
    std::printf(
        "agreement %-5s %-22s %-18s sha256 %s (tolerance: bit-exact)\n", sixty ? "60" : "7.5",
        c.clip.c_str(), "audio (decode+SRC)",
        digest == reference.meta()["audio_sha256"].get<std::string>() ? "equal" : "DIFFERS");
  }
}

std::vector<Case> AllCases() {
  std::vector<Case> cases;
  for (FeatureProfile p : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    for (const std::string& clip : ReferenceClips()) cases.push_back({p, clip});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Reference, ReferenceFrontEndTest, ::testing::ValuesIn(AllCases()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(info.param.profile == FeatureProfile::k60Fps
                                                  ? "fps60_"
                                                  : "fps7_5_") +
                                  info.param.clip;
                         });

TEST(DecoderTest, DecodingFromMemoryEqualsDecodingTheFile) {
  for (const std::string& clip : ReferenceClips()) {
    const std::string path = ReferenceAudioPath(clip);
    auto from_file = DecodeAudioFile(path);
    auto from_bytes = DecodeAudioBytes(ReadBytes(path));
    ASSERT_TRUE(from_file.ok() && from_bytes.ok()) << clip;
    EXPECT_EQ(from_file->samples, from_bytes->samples) << clip;
    EXPECT_EQ(from_file->sample_rate, from_bytes->sample_rate) << clip;
    EXPECT_EQ(from_file->channels, from_bytes->channels) << clip;
  }
}

TEST(LoaderTest, OverlappedDecodeAndResampleEqualsTheTwoSteps) {
  for (const std::string& clip : ReferenceClips()) {
    const std::string path = ReferenceAudioPath(clip);
    // Both profiles for one clip, the cheaper 7.5 fps profile for the others.
    std::vector<FeatureProfile> profiles = {FeatureProfile::k7_5Fps};
    if (clip == "synth120") profiles.push_back(FeatureProfile::k60Fps);
    for (FeatureProfile profile : profiles) {
      const double rate = ProfileSampleRate(profile);
      auto decoded = DecodeAudioFile(path);
      ASSERT_TRUE(decoded.ok());
      auto two_steps = ResampleLikeEssentia(decoded->samples, decoded->sample_rate, rate);
      auto loaded = audio::LoadMonoBytes(ReadBytes(path), rate, AudioLimits{});
      ASSERT_TRUE(two_steps.ok() && loaded.ok()) << clip;
      EXPECT_EQ(loaded->signal, *two_steps) << clip << " at " << rate;
      EXPECT_EQ(loaded->source_rate, decoded->sample_rate);
      EXPECT_EQ(loaded->source_channels, decoded->channels);
      EXPECT_EQ(loaded->source_frames, static_cast<int64_t>(decoded->samples.size()));
    }
  }
}

TEST(LoaderTest, ErrorsPropagateFromBothThreads) {
  EXPECT_TRUE(absl::IsInvalidArgument(audio::LoadMonoBytes({}, 3840, AudioLimits{}).status()));
  const std::vector<uint8_t> garbage(5000, 0x5a);
  EXPECT_TRUE(absl::IsInvalidArgument(audio::LoadMonoBytes(garbage, 3840, AudioLimits{}).status()));
  const std::string path = ReferenceAudioPath("synth120");
  EXPECT_TRUE(absl::IsInvalidArgument(audio::LoadMonoFile(path, -1, AudioLimits{}).status()));
}

TEST(ResamplerTest, PushingInPiecesIsBitIdenticalToOneShot) {
  std::vector<float> x(50001);
  for (size_t i = 0; i < x.size(); ++i)
    x[i] = static_cast<float>(0.5 * std::sin(0.003 * i) * std::cos(0.0007 * i));
  for (double in_rate : {44100.0, 3840.0}) {
    auto one_shot = ResampleLikeEssentia(x, in_rate, 7680);
    ASSERT_TRUE(one_shot.ok());
    for (size_t piece : {1u, 4095u, 4096u, 4097u, 16384u}) {
      auto r = audio::EssentiaResampler::Create(in_rate, 7680);
      ASSERT_TRUE(r.ok());
      for (size_t pos = 0; pos < x.size(); pos += piece) {
        const size_t n = std::min(piece, x.size() - pos);
        ASSERT_TRUE((*r)->Push(absl::MakeConstSpan(x.data() + pos, n)).ok());
      }
      auto out = (*r)->Finish();
      ASSERT_TRUE(out.ok());
      EXPECT_EQ(*out, *one_shot) << in_rate << " Hz in pieces of " << piece;
    }
  }
}

TEST(ResamplerTest, RatioIsComputedInFloat32LikeEssentia) {
  EXPECT_EQ(audio::EssentiaResampleRatio(48000, 3840), 0.07999999821186066);
  EXPECT_EQ(audio::EssentiaResampleRatio(44100, 3840), 0.08707483112812042);
  EXPECT_EQ(audio::EssentiaResampleRatio(48000, 30720), 0.6399999856948853);
  EXPECT_EQ(audio::EssentiaResampleRatio(3840, 30720), 8.0);
}

TEST(ResamplerTest, EqualRatesCopy) {
  const std::vector<float> x = {0.1f, -0.2f, 0.3f};
  auto y = ResampleLikeEssentia(x, 3840, 3840);
  ASSERT_TRUE(y.ok());
  EXPECT_EQ(*y, x);
}

TEST(ResamplerTest, LengthMultipleOf4096LosesTheFlushLikeEssentia) {
  // 48 kHz -> 3840 Hz: with n = 8 * 4096 the end_of_input call never happens and the last ~45
  // outputs are missing; one more input sample brings them back.
  std::vector<float> x(8 * 4096 + 1);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(0.5 * std::sin(0.01 * i));
  auto with_flush = ResampleLikeEssentia(x, 48000, 3840);
  x.pop_back();
  auto without_flush = ResampleLikeEssentia(x, 48000, 3840);
  ASSERT_TRUE(with_flush.ok() && without_flush.ok());
  const double full = 8 * 4096 * 0.07999999821186066;
  EXPECT_NEAR(static_cast<double>(with_flush->size()), full, 2.0);
  EXPECT_GT(with_flush->size(), without_flush->size() + 40);
  EXPECT_LT(with_flush->size(), without_flush->size() + 50);
  // Up to the missing tail both runs agree sample for sample (same chunking).
  for (size_t i = 0; i < without_flush->size(); ++i)
    ASSERT_EQ((*with_flush)[i], (*without_flush)[i]) << i;
}

TEST(ResamplerTest, RejectsBadRates) {
  const std::vector<float> x(100, 0.0f);
  EXPECT_TRUE(absl::IsInvalidArgument(ResampleLikeEssentia(x, 0, 3840).status()));
  EXPECT_TRUE(absl::IsInvalidArgument(ResampleLikeEssentia(x, -44100, 3840).status()));
  EXPECT_TRUE(absl::IsInvalidArgument(ResampleLikeEssentia(x, NAN, 3840).status()));
  EXPECT_TRUE(absl::IsInvalidArgument(ResampleLikeEssentia(x, 1, 30720).status()));  // ratio > 256
}

// A stereo test tone: 440 Hz left, 660 Hz right, amplitude 0.4.
std::vector<float> StereoTone(int sample_rate, double seconds) {
  const int frames = static_cast<int>(sample_rate * seconds);
  std::vector<float> x(2 * frames);
  for (int i = 0; i < frames; ++i) {
    x[2 * i] = static_cast<float>(0.4 * std::sin(2 * M_PI * 440 * i / sample_rate));
    x[2 * i + 1] = static_cast<float>(0.4 * std::sin(2 * M_PI * 660 * i / sample_rate));
  }
  return x;
}

// Best normalised correlation of `decoded` with the (L+R)/2 mix over lags up to +-max_lag (lossy
// codecs delay the signal).
double BestCorrelation(const std::vector<float>& decoded, const std::vector<float>& interleaved,
                       int max_lag) {
  const size_t frames = interleaved.size() / 2;
  std::vector<double> mix(frames);
  for (size_t i = 0; i < frames; ++i) mix[i] = 0.5 * (interleaved[2 * i] + interleaved[2 * i + 1]);
  double best = -1;
  for (int lag = -max_lag; lag <= max_lag; lag += 1) {
    double num = 0, da = 0, db = 0;
    for (size_t i = 4000; i + 4000 < frames; i += 3) {
      const int64_t j = static_cast<int64_t>(i) + lag;
      if (j < 0 || j >= static_cast<int64_t>(decoded.size())) continue;
      num += mix[i] * decoded[j];
      da += mix[i] * mix[i];
      db += static_cast<double>(decoded[j]) * decoded[j];
    }
    if (da > 0 && db > 0) best = std::max(best, num / std::sqrt(da * db));
  }
  return best;
}

struct Codec {
  std::string name;
  int format;
  int sample_rate;
  bool lossless;
};

class CodecTest : public ::testing::TestWithParam<Codec> {};

TEST_P(CodecTest, DecodesStereoToTheMonoMix) {
  const Codec& codec = GetParam();
  const std::vector<float> tone = StereoTone(codec.sample_rate, 2.0);
  TempDir dir("codec");
  const std::string path = dir.File(codec.name);
  ASSERT_OK(WriteAudioFile(path, tone, 2, codec.sample_rate, codec.format));
  auto decoded = DecodeAudioBytes(ReadBytes(path));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->channels, 2);
  EXPECT_EQ(decoded->sample_rate, codec.sample_rate);
  const double frames = tone.size() / 2.0;
  EXPECT_NEAR(static_cast<double>(decoded->samples.size()), frames, 0.1 * frames);
  if (codec.lossless) {
    ASSERT_EQ(decoded->samples.size(), tone.size() / 2);
    double err = 0;
    for (size_t i = 0; i < decoded->samples.size(); ++i) {
      err = std::max(err, std::fabs(decoded->samples[i] - 0.5 * (tone[2 * i] + tone[2 * i + 1])));
    }
    EXPECT_LT(err, 1.0 / 32768) << codec.name;  // 16-bit quantisation at most
  } else {
    EXPECT_GT(BestCorrelation(decoded->samples, tone, 3000), 0.95) << codec.name;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Formats, CodecTest,
    ::testing::Values(Codec{"wav_pcm16.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 44100, true},
                      Codec{"wav_pcm24.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_24, 22050, true},
                      Codec{"wav_float.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 48000, true},
                      Codec{"flac16.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 44100, true},
                      Codec{"vorbis.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 44100, false},
                      Codec{"opus.opus", SF_FORMAT_OGG | SF_FORMAT_OPUS, 48000, false},
                      Codec{"mp3.mp3", SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III, 44100, false}),
    [](const ::testing::TestParamInfo<Codec>& info) {
      std::string n = info.param.name;
      for (char& ch : n) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return n;
    });

TEST(DecoderTest, MoreThanTwoChannelsAreAveraged) {
  const std::vector<float> quad = {0.1f, 0.2f, 0.3f, 0.4f, -0.4f, 0.0f, 0.0f, 0.0f};
  TempDir dir("decoder");
  const std::string path = dir.File("quad.wav");
  ASSERT_OK(WriteAudioFile(path, quad, 4, 8000, SF_FORMAT_WAV | SF_FORMAT_FLOAT));
  auto decoded = DecodeAudioFile(path);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->channels, 4);
  ASSERT_EQ(decoded->samples.size(), 2u);
  EXPECT_FLOAT_EQ(decoded->samples[0], 0.25f);
  EXPECT_FLOAT_EQ(decoded->samples[1], -0.1f);
}

TEST(DecoderTest, StereoMixIsFloat32Sum) {
  const std::vector<float> stereo = {0.1f, 0.7f, -1.0f, 0.3f};
  TempDir dir("decoder");
  const std::string path = dir.File("stereo_float.wav");
  ASSERT_OK(WriteAudioFile(path, stereo, 2, 44100, SF_FORMAT_WAV | SF_FORMAT_FLOAT));
  auto decoded = DecodeAudioFile(path);
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(decoded->samples[0], (0.1f + 0.7f) * 0.5f);
  EXPECT_EQ(decoded->samples[1], (-1.0f + 0.3f) * 0.5f);
}

TEST(FrontEndTest, FileAndBytesGiveTheSameFeatures) {
  const std::string path = ReferenceAudioPath("clicks_sparse_3840");
  ASSERT_OK_AND_ASSIGN(const ReferenceClip reference,
                       ReferenceClip::Load(FeatureProfile::k7_5Fps, "clicks_sparse_3840"));
  auto a = ExtractFeaturesFromFile(path, FeatureProfile::k7_5Fps);
  auto b = ExtractFeaturesFromBytes(ReadBytes(path), FeatureProfile::k7_5Fps);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->num_frames, reference.meta()["T"].get<int64_t>());
  EXPECT_EQ(a->features, b->features);
  EXPECT_EQ(a->beat_frames, reference.meta()["beat_frames"].get<std::vector<int64_t>>());
  EXPECT_EQ(a->bpm, reference.meta()["bpm"].get<double>());
  EXPECT_NEAR(a->tuning, reference.meta()["tuning_bins36"].get<double>(), 1e-12);
  EXPECT_EQ(ProfileFps(FeatureProfile::k7_5Fps), 7.5);
  EXPECT_EQ(ProfileFps(FeatureProfile::k60Fps), 60.0);
}

TEST(FrontEndTest, MusicBeatsAreLibrosasBeatsAtThe60FpsRate) {
  // The 7.5 fps profile's beat column is zero; the music beats it reports instead are exactly
  // librosa's beat_track of the 60 fps profile (the reference data's beat frames / 60), and the
  // features do not change.
  int checked = 0;
  for (const std::string& clip : ReferenceClips()) {
    absl::StatusOr<ReferenceClip> reference60 = ReferenceClip::Load(FeatureProfile::k60Fps, clip);
    if (!reference60.ok()) continue;  // no 60 fps reference for this clip
    SCOPED_TRACE(clip);
    const std::string path = ReferenceAudioPath(clip);
    ASSERT_OK_AND_ASSIGN(const MusicFeatures plain,
                         ExtractFeaturesFromFile(path, FeatureProfile::k7_5Fps));
    ASSERT_OK_AND_ASSIGN(
        const MusicFeatures with_beats,
        ExtractFeaturesFromBytes(ReadBytes(path), FeatureProfile::k7_5Fps, AudioLimits{},
                                 ExtractOptions{.music_beats = true}));
    EXPECT_FALSE(plain.music_beats.tracked);
    EXPECT_TRUE(with_beats.music_beats.tracked);
    EXPECT_EQ(with_beats.features, plain.features);
    EXPECT_EQ(with_beats.beat_frames, plain.beat_frames);
    std::vector<double> expected;
    for (int64_t f : reference60->meta()["beat_frames"].get<std::vector<int64_t>>()) {
      expected.push_back(static_cast<double>(f) / 60.0);
    }
    EXPECT_EQ(with_beats.music_beats.seconds, expected);
    EXPECT_EQ(with_beats.music_beats.bpm, reference60->meta()["bpm"].get<double>());
    ++checked;
  }
  EXPECT_GE(checked, 2);
}

TEST(FrontEndTest, MusicBeatsOfA120BpmClipAreHalfASecondApart) {
  ASSERT_OK_AND_ASSIGN(
      const MusicFeatures features,
      ExtractFeaturesFromFile(ReferenceAudioPath("synth120"), FeatureProfile::k7_5Fps,
                              AudioLimits{}, ExtractOptions{.music_beats = true}));
  EXPECT_EQ(features.bpm, 0);  // the 7.5 fps profile's own tempo: no onsets at 3840 Hz
  EXPECT_NEAR(features.music_beats.bpm, 120, 3);
  const std::vector<double>& t = features.music_beats.seconds;
  ASSERT_GE(t.size(), 8u);
  for (size_t i = 1; i < t.size(); ++i) EXPECT_NEAR(t[i] - t[i - 1], 0.5, 0.05) << "beat " << i;
}

TEST(LoaderTest, OneDecodeAtSeveralRatesEqualsOneLoadPerRate) {
  const std::string path = ReferenceAudioPath("synth120");
  const double rates[] = {3840, 30720};
  ASSERT_OK_AND_ASSIGN(const std::vector<audio::LoadedAudio> both,
                       audio::LoadMonoFileAtRates(path, rates, AudioLimits{}));
  ASSERT_EQ(both.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    ASSERT_OK_AND_ASSIGN(const audio::LoadedAudio one,
                         audio::LoadMonoFile(path, rates[i], AudioLimits{}));
    EXPECT_EQ(both[i].signal, one.signal) << rates[i];
  }
}

}  // namespace
}  // namespace bailando
