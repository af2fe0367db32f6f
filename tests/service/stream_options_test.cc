// Option resolution and feature-frame validation: defaults, and a precise INVALID_ARGUMENT for
// every bad field (PcmFormat through the live front end's own check, ValidatePcmFormat).
#include "service/rpc/stream_options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/service/pcm_options.h"

namespace bailando::service {
namespace {

ModelInfo TinyInfo() {
  ModelInfo info;
  info.name = "tiny";
  info.codebook_size_up = 64;
  info.codebook_size_down = 32;
  info.block_size = 29;
  info.frames_per_code = 8;
  info.default_start_up = 42;
  info.default_start_down = 12;
  return info;
}

v1::GenerateOptions FeatureOptions() {
  v1::GenerateOptions options;
  options.set_input(v1::INPUT_KIND_FEATURES);
  return options;
}

void ExpectInvalid(const v1::GenerateOptions& options, const std::string& mentions,
                   bool audio_rpc = false) {
  const absl::StatusOr<StreamOptions> resolved =
      ResolveStreamOptions(options, TinyInfo(), 100, audio_rpc, ValidatePcmFormat);
  ASSERT_EQ(resolved.status().code(), absl::StatusCode::kInvalidArgument) << mentions;
  EXPECT_NE(resolved.status().message().find(mentions), std::string::npos) << resolved.status();
}

TEST(StreamOptionsTest, DefaultsComeFromTheModel) {
  const StreamOptions resolved =
      *ResolveStreamOptions(FeatureOptions(), TinyInfo(), 100, false, ValidatePcmFormat);
  EXPECT_EQ(resolved.input, v1::INPUT_KIND_FEATURES);
  EXPECT_EQ(resolved.session.start_up, 42);
  EXPECT_EQ(resolved.session.start_down, 12);
  EXPECT_EQ(resolved.session.shift, 0);
  EXPECT_FALSE(resolved.low_latency);
  EXPECT_EQ(resolved.declared_music_frames, 0);
  EXPECT_EQ(resolved.cleanup, motion::MotionCleanup::kNone);  // UNSPECIFIED = NONE
  EXPECT_FALSE(resolved.foot_contacts);
}

TEST(StreamOptionsTest, CleanupAndFootContactsAreRead) {
  for (const auto& [proto, cleanup] :
       std::vector<std::pair<v1::MotionCleanup, motion::MotionCleanup>>{
           {v1::MOTION_CLEANUP_NONE, motion::MotionCleanup::kNone},
           {v1::MOTION_CLEANUP_RIGID, motion::MotionCleanup::kRigid},
           {v1::MOTION_CLEANUP_FOOT_LOCK, motion::MotionCleanup::kFootLock}}) {
    v1::GenerateOptions o = FeatureOptions();
    o.mutable_output()->set_cleanup(proto);
    o.mutable_output()->set_foot_contacts(true);
    const StreamOptions resolved =
        *ResolveStreamOptions(o, TinyInfo(), 100, false, ValidatePcmFormat);
    EXPECT_EQ(resolved.cleanup, cleanup);
    EXPECT_TRUE(resolved.foot_contacts);
    EXPECT_EQ(CleanupToProto(cleanup), proto);
  }
}

TEST(StreamOptionsTest, ExplicitValuesAreKept) {
  v1::GenerateOptions options = FeatureOptions();
  options.set_model("tiny");
  options.set_start_code_up(0);
  options.set_start_code_down(31);
  options.set_shift(28);
  options.set_latency_mode(v1::LATENCY_MODE_LOW);
  options.set_music_frames(100);
  options.mutable_output()->set_omit_codes(true);
  const StreamOptions resolved =
      *ResolveStreamOptions(options, TinyInfo(), 100, false, ValidatePcmFormat);
  EXPECT_EQ(resolved.session.start_up, 0);
  EXPECT_EQ(resolved.session.start_down, 31);
  EXPECT_EQ(resolved.session.shift, 28);
  EXPECT_TRUE(resolved.low_latency);
  EXPECT_TRUE(resolved.omit_codes);
  EXPECT_EQ(resolved.declared_music_frames, 100);
}

TEST(StreamOptionsTest, GenerateFromAudioImpliesAudioInput) {
  EXPECT_EQ(
      ResolveStreamOptions(v1::GenerateOptions(), TinyInfo(), 100, true, ValidatePcmFormat)->input,
      v1::INPUT_KIND_AUDIO);
  // Also when the options say PCM: the request is a whole file.
  v1::GenerateOptions pcm;
  pcm.set_input(v1::INPUT_KIND_PCM);
  EXPECT_EQ(ResolveStreamOptions(pcm, TinyInfo(), 100, true, ValidatePcmFormat)->input,
            v1::INPUT_KIND_AUDIO);
}

TEST(StreamOptionsTest, PcmInputCarriesItsFormat) {
  const absl::StatusOr<StreamOptions> f32 = ResolveStreamOptions(
      PcmOptions(44100, 2, v1::PCM_ENCODING_F32LE), TinyInfo(), 100, false, ValidatePcmFormat);
  ASSERT_TRUE(f32.ok()) << f32.status();
  EXPECT_EQ(f32->input, v1::INPUT_KIND_PCM);
  EXPECT_TRUE(f32->live());
  EXPECT_EQ(f32->pcm.sample_rate_hz, 44100);
  EXPECT_EQ(f32->pcm.channels, 2);
  EXPECT_EQ(f32->pcm.encoding, PcmEncoding::kF32Le);
  EXPECT_EQ(f32->declared_music_frames, 0);
  // The ends of the ranges are allowed.
  for (const auto& [rate, channels] : {std::pair{8000, 1}, std::pair{192000, 8}}) {
    const absl::StatusOr<StreamOptions> s16 =
        ResolveStreamOptions(PcmOptions(rate, channels, v1::PCM_ENCODING_S16LE), TinyInfo(), 100,
                             false, ValidatePcmFormat);
    ASSERT_TRUE(s16.ok()) << rate << " Hz, " << channels << " channels: " << s16.status();
    EXPECT_EQ(s16->pcm.encoding, PcmEncoding::kS16Le);
    EXPECT_EQ(s16->pcm.sample_rate_hz, rate);
    EXPECT_EQ(s16->pcm.channels, channels);
  }
  EXPECT_FALSE(
      ResolveStreamOptions(FeatureOptions(), TinyInfo(), 100, false, ValidatePcmFormat)->live());
}

TEST(StreamOptionsTest, EveryBadPcmFieldIsNamed) {
  v1::GenerateOptions o = PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE);
  o.clear_pcm();
  ExpectInvalid(o, "options.pcm is required with INPUT_KIND_PCM");
  ExpectInvalid(PcmOptions(7999, 2, v1::PCM_ENCODING_S16LE), "options.pcm.sample_rate_hz");
  ExpectInvalid(PcmOptions(192001, 2, v1::PCM_ENCODING_S16LE), "options.pcm.sample_rate_hz");
  ExpectInvalid(PcmOptions(0, 2, v1::PCM_ENCODING_S16LE), "options.pcm.sample_rate_hz");
  ExpectInvalid(PcmOptions(48000, 0, v1::PCM_ENCODING_S16LE), "options.pcm.channels");
  ExpectInvalid(PcmOptions(48000, 9, v1::PCM_ENCODING_F32LE), "options.pcm.channels");
  ExpectInvalid(PcmOptions(48000, 2, v1::PCM_ENCODING_UNSPECIFIED),
                "options.pcm.encoding = 0: must be PCM_ENCODING_S16LE (1) or PCM_ENCODING_F32LE");
  ExpectInvalid(PcmOptions(48000, 2, static_cast<v1::PcmEncoding>(9)), "options.pcm.encoding = 9");
  // A format for another input kind is a mistake, not something to ignore.
  o = FeatureOptions();
  *o.mutable_pcm() = PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE).pcm();
  ExpectInvalid(o,
                "options.pcm is for INPUT_KIND_PCM only (this stream's input is "
                "INPUT_KIND_FEATURES)");
  o.set_input(v1::INPUT_KIND_AUDIO);
  ExpectInvalid(o, "options.pcm is for INPUT_KIND_PCM only");
  o = PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE);
  o.set_music_frames(10);
  ExpectInvalid(o, "options.music_frames is for feature input only (a live stream");
}

TEST(StreamOptionsTest, PcmNeedsALiveFrontEnd) {
  const absl::StatusOr<StreamOptions> resolved =
      ResolveStreamOptions(PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE), TinyInfo(), 100, false,
                           /*validate_pcm=*/{});
  EXPECT_EQ(resolved.status().code(), absl::StatusCode::kUnimplemented) << resolved.status();
}

TEST(StreamOptionsTest, EveryBadFieldIsNamed) {
  ExpectInvalid(v1::GenerateOptions(),
                "options.input = 0: must be INPUT_KIND_AUDIO (1), INPUT_KIND_FEATURES (2) or "
                "INPUT_KIND_PCM (3)");
  v1::GenerateOptions unknown;
  unknown.set_input(static_cast<v1::InputKind>(4));
  ExpectInvalid(unknown, "options.input = 4");
  v1::GenerateOptions o = FeatureOptions();
  o = FeatureOptions();
  o.set_start_code_up(64);
  ExpectInvalid(o, "options.start_code_up = 64 is outside [0, 64)");
  o = FeatureOptions();
  o.set_start_code_down(-1);
  ExpectInvalid(o, "options.start_code_down = -1 is outside [0, 32)");
  o = FeatureOptions();
  o.set_shift(29);
  ExpectInvalid(o, "options.shift = 29 is outside [0, 28]");
  o = FeatureOptions();
  o.set_latency_mode(static_cast<v1::LatencyMode>(7));
  ExpectInvalid(o, "options.latency_mode = 7");
  o = FeatureOptions();
  o.mutable_output()->set_cleanup(static_cast<v1::MotionCleanup>(4));
  ExpectInvalid(o, "options.output.cleanup = 4 is not a MotionCleanup");
  o = FeatureOptions();
  o.set_music_frames(101);
  ExpectInvalid(o, "options.music_frames = 101 is outside [2, 100]");
  o = FeatureOptions();
  o.set_input(v1::INPUT_KIND_AUDIO);
  o.set_music_frames(10);
  ExpectInvalid(o, "feature input only");
}

TEST(StreamOptionsTest, FeatureFramesMustBeWholeAndFinite) {
  std::vector<float> frames(2 * kMusicFeatureDim, 0.5f);
  EXPECT_TRUE(ValidateFeatureFrames(frames, 2, 0).ok());
  EXPECT_EQ(ValidateFeatureFrames({}, 2, 0).code(), absl::StatusCode::kInvalidArgument);
  const std::vector<float> ragged(kMusicFeatureDim + 1, 0.f);
  const absl::Status width = ValidateFeatureFrames(ragged, 3, 0);
  EXPECT_EQ(width.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(width.message().find("439 floats is not a positive multiple of 438"), std::string::npos)
      << width;
  frames[kMusicFeatureDim + 17] = std::numeric_limits<float>::quiet_NaN();
  const absl::Status nan = ValidateFeatureFrames(frames, 4, 10);
  EXPECT_EQ(nan.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(nan.message().find("music frame 11, column 17 is nan"), std::string::npos) << nan;
  frames[kMusicFeatureDim + 17] = INFINITY;
  EXPECT_EQ(ValidateFeatureFrames(frames, 4, 10).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace bailando::service
