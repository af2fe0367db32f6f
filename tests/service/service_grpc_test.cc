// End-to-end tests of bailando-server over real gRPC on 127.0.0.1, run against the facade TEST
// DOUBLE and the real reference model (tests/data/bailando-tiny): parity with the offline
// generator (features and audio), batching invariance, cancellation, overload, bad input,
// deadlines, slow readers, graceful shutdown, health, reflection, metrics.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <limits>
#include <map>
#include <string>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/common/smpl_skeleton.h"
#include "core/model/precision.h"
#include "core/motion/dance_file.h"
#include "core/motion/kinematics.h"
#include "core/motion/motion_cleanup.h"
#include "proto/bad_request.h"
#include "service/rpc/stream_messages.h"
#include "service/rpc/stream_options.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando::testing {
namespace {

using namespace std::chrono_literals;
using client::GenerationResult;
using client::MusicInput;

struct FakeEnvType {
  static std::shared_ptr<ServiceTestEnv> Get() {
    static std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
    return env;
  }
  static std::string Name() { return "FakeModel"; }
};
struct TinyEnvType {
  static std::shared_ptr<ServiceTestEnv> Get() { return MakeTinyModelEnv(); }
  static std::string Name() { return "TinyModel"; }
};
using Envs = ::testing::Types<FakeEnvType, TinyEnvType>;
struct EnvNames {
  template <class T>
  static std::string GetName(int) {
    return T::Name();
  }
};

template <class E>
class ServiceGrpcTest : public ::testing::Test {
 protected:
  void SetUp() override {
    env_ = E::Get();
    ASSERT_NE(env_, nullptr);
  }
  std::unique_ptr<TestServer> Start(const std::function<void(service::ServerConfig&)>& tweak = {}) {
    return TestServer::Start(*env_, tweak);
  }
  const ServiceTestEnv& env() const { return *env_; }
  double tolerance() const { return env_->joint_relative_tolerance; }

  std::shared_ptr<ServiceTestEnv> env_;
};
TYPED_TEST_SUITE(ServiceGrpcTest, Envs, EnvNames);

int64_t Frames(const std::vector<float>& music) {
  return static_cast<int64_t>(music.size() / kMusicFeatureDim);
}

std::vector<double> BeatTimes(const std::vector<float>& music) {
  std::vector<double> times;
  service::AppendBeatTimes(music, 0, &times);
  return times;
}

TYPED_TEST(ServiceGrpcTest, FeatureStreamMatchesTheOfflineGenerator) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(40, 1);
  auto stream = server->client().StartGenerate({}, MusicInput::Features(music));
  absl::StatusOr<GenerationResult> result = server->client().Collect(*stream);
  ASSERT_TRUE(result.ok()) << result.status();
  const OfflineResult offline = Offline(this->env(), music);
  EXPECT_EQ(result->codes_up, offline.codes.up);
  EXPECT_EQ(result->codes_down, offline.codes.down);
  EXPECT_TRUE(JointsNear(result->joints, offline.joints, this->tolerance()));

  const v1::StreamHeader& header = result->header;
  EXPECT_EQ(header.fps(), 60);
  EXPECT_EQ(header.music_fps(), 7.5);
  EXPECT_EQ(header.frames_per_code(), 8);
  ASSERT_EQ(header.joint_names_size(), 24);
  EXPECT_EQ(header.joint_names(0), "pelvis");
  EXPECT_EQ(header.joint_names(15), "head");
  EXPECT_EQ(header.joint_names(23), "right_hand");
  EXPECT_EQ(header.coordinates().units(), "metres");
  EXPECT_EQ(header.coordinates().up_axis(), "+y");
  EXPECT_EQ(header.expected_frames(), 320);  // the client declared 40 frames
  EXPECT_EQ(header.model(), this->env().reference->info().name);
  EXPECT_EQ(header.start_code_up(), this->env().reference->info().default_start_up);

  const v1::GenerationSummary& summary = result->summary;
  EXPECT_EQ(summary.frames(), 320);
  EXPECT_EQ(summary.codes(), 40);
  EXPECT_EQ(summary.music_frames(), 40);
  EXPECT_EQ(
      std::vector<double>(summary.beat_times_seconds().begin(), summary.beat_times_seconds().end()),
      BeatTimes(music));
  EXPECT_EQ(summary.timings().steps(), 39);
  EXPECT_GT(summary.timings().time_to_first_frame_seconds(), 0);
  EXPECT_GE(summary.timings().total_seconds(), summary.timings().generation_seconds());
}

TYPED_TEST(ServiceGrpcTest, OptionsReachTheModel) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(45, 2);
  v1::GenerateOptions options;
  options.set_start_code_up(3);
  options.set_start_code_down(4);
  options.set_shift(15);
  options.mutable_output()->set_omit_joints(true);
  auto stream = server->client().StartGenerate(options, MusicInput::Features(music));
  absl::StatusOr<GenerationResult> result = server->client().Collect(*stream);
  ASSERT_TRUE(result.ok()) << result.status();
  SessionOptions session;
  session.start_up = 3;
  session.start_down = 4;
  session.shift = 15;
  const OfflineResult offline = Offline(this->env(), music, session);
  EXPECT_EQ(result->codes_up, offline.codes.up);
  EXPECT_EQ(result->codes_down, offline.codes.down);
  EXPECT_TRUE(result->joints.empty());  // omit_joints
  EXPECT_EQ(result->summary.frames(), 360);
  EXPECT_EQ(result->header.shift(), 15);
}

TYPED_TEST(ServiceGrpcTest, AudioStreamAndWholeFileMatchTheOfflineGenerator) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  const std::vector<float> features = AudioFeaturesOf(this->env(), this->env().audio);
  ASSERT_GE(Frames(features), 2);
  const OfflineResult offline = Offline(this->env(), features);
  for (bool whole_file : {false, true}) {
    SCOPED_TRACE(whole_file ? "GenerateFromAudio" : "Generate with audio chunks");
    auto stream = whole_file
                      ? server->client().StartGenerateFromAudio({}, this->env().audio)
                      : server->client().StartGenerate({}, MusicInput::Audio(this->env().audio));
    absl::StatusOr<GenerationResult> result = server->client().Collect(*stream);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->codes_up, offline.codes.up);
    EXPECT_EQ(result->codes_down, offline.codes.down);
    EXPECT_TRUE(JointsNear(result->joints, offline.joints, this->tolerance()));
    EXPECT_EQ(result->header.expected_frames(), 8 * Frames(features));
    EXPECT_EQ(result->summary.music_frames(), Frames(features));
    // Audio input: the music's beats, not the (zero at 7.5 fps) beat column.
    const MusicBeats beats = AudioMusicBeatsOf(this->env(), this->env().audio);
    EXPECT_EQ(std::vector<double>(result->summary.beat_times_seconds().begin(),
                                  result->summary.beat_times_seconds().end()),
              beats.seconds);
    EXPECT_EQ(result->summary.bpm(), beats.bpm);
    EXPECT_GT(result->summary.timings().featurize_seconds(), 0);
  }
}

TYPED_TEST(ServiceGrpcTest, ExtractFeaturesReturnsTheFrontEndsFeatures) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  absl::StatusOr<v1::ExtractFeaturesResponse> response =
      server->client().ExtractFeatures(this->env().audio, v1::FEATURE_PROFILE_7_5_FPS);
  ASSERT_TRUE(response.ok()) << response.status();
  const std::vector<float> expected = AudioFeaturesOf(this->env(), this->env().audio);
  EXPECT_EQ(response->num_frames(), Frames(expected));
  EXPECT_EQ(response->feature_dim(), 438);
  EXPECT_EQ(response->fps(), 7.5);
  EXPECT_EQ(std::vector<float>(response->features().begin(), response->features().end()), expected);
  EXPECT_EQ(response->beat_times_seconds_size(), response->beat_frames_size());
  const MusicBeats beats = AudioMusicBeatsOf(this->env(), this->env().audio);
  EXPECT_EQ(std::vector<double>(response->music_beat_times_seconds().begin(),
                                response->music_beat_times_seconds().end()),
            beats.seconds);
  EXPECT_EQ(response->music_bpm(), beats.bpm);
}

TYPED_TEST(ServiceGrpcTest, ConcurrentStreamsAreBatchedAndEachEqualsItsResultAlone) {
  auto server = this->Start([](service::ServerConfig& c) {
    c.scheduler.max_batch = 8;
    c.scheduler.max_queue_delay = absl::Milliseconds(5);
  });
  ASSERT_NE(server, nullptr);
  constexpr int kStreams = 8;
  std::vector<std::vector<float>> musics;
  std::vector<GenerationResult> alone;
  for (int i = 0; i < kStreams; ++i) {
    musics.push_back(MakeMusic(30 + 4 * i, 200 + i));
    auto stream = server->client().StartGenerate({}, MusicInput::Features(musics[i]));
    absl::StatusOr<GenerationResult> result = server->client().Collect(*stream);
    ASSERT_TRUE(result.ok()) << result.status();
    alone.push_back(*result);
  }
  const service::Histogram::Snapshot before =
      server->server().context().metrics().batch_size.snapshot();
  std::vector<absl::StatusOr<GenerationResult>> together(kStreams, absl::UnknownError("not run"));
  std::vector<std::thread> threads;
  for (int i = 0; i < kStreams; ++i) {
    threads.emplace_back([&, i] {
      auto stream = server->client().StartGenerate({}, MusicInput::Features(musics[i]));
      together[i] = server->client().Collect(*stream);
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < kStreams; ++i) {
    ASSERT_TRUE(together[i].ok()) << together[i].status();
    EXPECT_EQ(together[i]->codes_up, alone[i].codes_up) << i;
    EXPECT_EQ(together[i]->codes_down, alone[i].codes_down) << i;
    EXPECT_EQ(together[i]->codes_up, Offline(this->env(), musics[i]).codes.up) << i;
    EXPECT_TRUE(JointsNear(together[i]->joints, alone[i].joints, this->tolerance())) << i;
  }
  const service::Histogram::Snapshot after =
      server->server().context().metrics().batch_size.snapshot();
  const double steps = static_cast<double>(after.count - before.count);
  const double stream_steps = after.sum - before.sum;
  ASSERT_GT(steps, 0);
  EXPECT_GT(stream_steps / steps, 1.2) << "the concurrent streams were hardly batched";
  EXPECT_LE(after.cumulative_counts[5] - before.cumulative_counts[5],
            after.count - before.count);  // le=8: nothing above max_batch
  EXPECT_EQ(after.cumulative_counts[5], after.count);
}

TYPED_TEST(ServiceGrpcTest, LowLatencyModeEmitsBeforeExactModeWithTheSameCodes) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  absl::StatusOr<v1::GetModelInfoResponse> info = server->client().GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  const int64_t context = info->decode_context_codes();
  if (context < 2)
    GTEST_SKIP() << "decode context " << context << " is too short to tell the modes apart";
  const std::vector<float> music = MakeMusic(context + 20, 5);
  const std::vector<float> head(music.begin(), music.begin() + context * kMusicFeatureDim);
  const std::vector<float> tail(music.begin() + context * kMusicFeatureDim, music.end());
  v1::GenerateOptions low_options = FeatureOptions();
  low_options.set_latency_mode(v1::LATENCY_MODE_LOW);
  ManualStream exact(server->client().channel());
  ManualStream low(server->client().channel());
  ASSERT_TRUE(exact.SendOptions(FeatureOptions()));
  ASSERT_TRUE(low.SendOptions(low_options));
  ASSERT_TRUE(exact.SendFeatures(head));
  ASSERT_TRUE(low.SendFeatures(head));
  // `context` frames -> `context` codes: low latency sends them, exact mode waits for lookahead.
  EXPECT_TRUE(low.WaitForMotion(1));
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(exact.result().joints.size(), 0u);
  ASSERT_TRUE(exact.SendFeatures(tail));
  ASSERT_TRUE(low.SendFeatures(tail));
  exact.CloseInput();
  low.CloseInput();
  ASSERT_TRUE(exact.Finish().ok());
  ASSERT_TRUE(low.Finish().ok());
  const OfflineResult offline = Offline(this->env(), music);
  EXPECT_EQ(exact.result().codes_up, offline.codes.up);
  EXPECT_EQ(low.result().codes_up, offline.codes.up);
  EXPECT_EQ(low.result().codes_down, offline.codes.down);
  EXPECT_TRUE(JointsNear(exact.result().joints, offline.joints, this->tolerance()));
  EXPECT_EQ(low.result().joints.size(), offline.joints.size());
}

TYPED_TEST(ServiceGrpcTest, CancellingAStreamFreesItsSlot) {
  auto server = this->Start([](service::ServerConfig& c) {
    c.max_active_streams = 1;
    c.max_queued_streams = 1;
  });
  ASSERT_NE(server, nullptr);
  service::Admission& admission = server->server().context().admission();
  ManualStream first(server->client().channel());
  ASSERT_TRUE(first.SendOptions(FeatureOptions()));
  ASSERT_TRUE(first.SendFeatures(MakeMusic(5, 1)));
  ASSERT_TRUE(WaitUntil([&] { return admission.active() == 1; }));

  const std::vector<float> music = MakeMusic(20, 2);
  absl::StatusOr<GenerationResult> second = absl::UnknownError("not run");
  std::thread waiter([&] {
    auto stream = server->client().StartGenerate({}, MusicInput::Features(music));
    second = server->client().Collect(*stream);
  });
  ASSERT_TRUE(WaitUntil([&] { return admission.queued() == 1; }));
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(admission.queued(), 1);  // still waiting behind the first stream

  first.Cancel();
  EXPECT_EQ(first.Finish().error_code(), grpc::StatusCode::CANCELLED);
  waiter.join();
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->codes_up, Offline(this->env(), music).codes.up);
  EXPECT_TRUE(WaitUntil([&] { return admission.active() == 0 && admission.queued() == 0; }));
  EXPECT_TRUE(WaitUntil([&] {
    return server->server().context().metrics().cancellations.value() == 1;
  })) << server->server().context().metrics().cancellations.value()
      << " cancellations; finished: " << server->server().context().metrics().registry.RenderText();
}

TYPED_TEST(ServiceGrpcTest, OverloadIsRejectedAtOnceAndNobodyElseSuffers) {
  auto server = this->Start([](service::ServerConfig& c) {
    c.max_active_streams = 2;
    c.max_queued_streams = 1;
  });
  ASSERT_NE(server, nullptr);
  service::Admission& admission = server->server().context().admission();
  const std::vector<float> music = MakeMusic(24, 3);
  const std::vector<float> head(music.begin(), music.begin() + 4 * kMusicFeatureDim);
  const std::vector<float> tail(music.begin() + 4 * kMusicFeatureDim, music.end());
  ManualStream a(server->client().channel());
  ManualStream b(server->client().channel());
  for (ManualStream* s : {&a, &b}) {
    ASSERT_TRUE(s->SendOptions(FeatureOptions()));
    ASSERT_TRUE(s->SendFeatures(head));
  }
  ASSERT_TRUE(WaitUntil([&] { return admission.active() == 2; }));
  absl::StatusOr<GenerationResult> queued = absl::UnknownError("not run");
  std::thread waiter([&] {
    auto stream = server->client().StartGenerate({}, MusicInput::Features(music));
    queued = server->client().Collect(*stream);
  });
  ASSERT_TRUE(WaitUntil([&] { return admission.queued() == 1; }));

  const auto start = std::chrono::steady_clock::now();
  auto rejected_stream = server->client().StartGenerate({}, MusicInput::Features(music));
  absl::StatusOr<GenerationResult> rejected = server->client().Collect(*rejected_stream);
  EXPECT_EQ(rejected.status().code(), absl::StatusCode::kResourceExhausted) << rejected.status();
  EXPECT_NE(rejected.status().message().find("capacity"), std::string::npos);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);

  const OfflineResult offline = Offline(this->env(), music);
  for (ManualStream* s : {&a, &b}) {
    ASSERT_TRUE(s->SendFeatures(tail));
    s->CloseInput();
    ASSERT_TRUE(s->Finish().ok());
    EXPECT_EQ(s->result().codes_up, offline.codes.up);
    EXPECT_TRUE(JointsNear(s->result().joints, offline.joints, this->tolerance()));
  }
  waiter.join();
  ASSERT_TRUE(queued.ok()) << queued.status();
  EXPECT_EQ(queued->codes_up, offline.codes.up);
  EXPECT_EQ(server->server().context().metrics().rejections.Snapshot()["queue_full"], 1u);
}

TYPED_TEST(ServiceGrpcTest, BadInputOfEachKindIsInvalidArgument) {
  auto server = this->Start([](service::ServerConfig& c) {
    c.max_message_bytes = 64 << 10;
    c.max_audio_bytes = 256 << 10;
    c.max_music_frames = 100;
    c.max_audio_seconds = 5;
  });
  ASSERT_NE(server, nullptr);
  const std::vector<float> two = MakeMusic(2, 1);
  std::vector<float> nan_frames = MakeMusic(3, 2);
  nan_frames[kMusicFeatureDim + 9] = std::numeric_limits<float>::quiet_NaN();
  const auto with = [](v1::GenerateOptions options,
                       const std::function<void(v1::GenerateOptions&)>& edit) {
    edit(options);
    return OptionsMessage(options);
  };
  const auto audio_stream = [](const std::string& audio) {  // options, then 32 KiB chunks
    std::vector<v1::GenerateRequest> messages = {OptionsMessage(AudioOptions())};
    for (size_t offset = 0; offset < audio.size(); offset += 32 << 10) {
      messages.push_back(AudioMessage(audio.substr(offset, 32 << 10)));
    }
    return messages;
  };
  const std::string garbage =
      "BAD" + std::string(5000, 'x');  // neither the fake nor libsndfile decodes it
  struct Case {
    std::string name;
    std::vector<v1::GenerateRequest> messages;
    std::string mentions;
  };
  const std::vector<Case> cases = {
      {"no messages", {}, "ended before its options"},
      {"features before options", {FeaturesMessage(two)}, "first message must carry the options"},
      {"options twice",
       {OptionsMessage(FeatureOptions()), OptionsMessage(FeatureOptions())},
       "options again"},
      {"empty message",
       {OptionsMessage(FeatureOptions()), v1::GenerateRequest()},
       "has no payload"},
      {"input kind missing", {OptionsMessage(v1::GenerateOptions())}, "options.input"},
      {"start code out of range",
       {with(FeatureOptions(), [](auto& o) { o.set_start_code_up(1 << 20); })},
       "options.start_code_up"},
      {"negative start code",
       {with(FeatureOptions(), [](auto& o) { o.set_start_code_down(-1); })},
       "options.start_code_down"},
      {"shift out of range",
       {with(FeatureOptions(), [](auto& o) { o.set_shift(99); })},
       "options.shift = 99"},
      {"unknown latency mode",
       {with(FeatureOptions(),
             [](auto& o) { o.set_latency_mode(static_cast<v1::LatencyMode>(9)); })},
       "options.latency_mode"},
      {"malformed model name",
       {with(FeatureOptions(), [](auto& o) { o.set_model("somebody:else"); })},
       "options.model"},
      {"declared frames out of range",
       {with(FeatureOptions(), [](auto& o) { o.set_music_frames(5000); })},
       "options.music_frames"},
      {"ragged features",
       {OptionsMessage(FeatureOptions()),
        FeaturesMessage(std::vector<float>(kMusicFeatureDim + 1, 0.f))},
       "439 floats is not a positive multiple of 438"},
      {"NaN feature",
       {OptionsMessage(FeatureOptions()), FeaturesMessage(nan_frames)},
       "music frame 1, column 9 is nan"},
      {"audio in a feature stream",
       {OptionsMessage(FeatureOptions()), AudioMessage("RIFF")},
       "options.input is INPUT_KIND_FEATURES"},
      {"features in an audio stream",
       {OptionsMessage(AudioOptions()), FeaturesMessage(two)},
       "options.input is INPUT_KIND_AUDIO"},
      {"message too large",
       {OptionsMessage(FeatureOptions()), FeaturesMessage(MakeMusic(40, 3))},
       "max_message_bytes"},
      {"too many music frames",
       {OptionsMessage(FeatureOptions()), FeaturesMessage(MakeMusic(30, 4)),
        FeaturesMessage(MakeMusic(30, 5)), FeaturesMessage(MakeMusic(30, 6)),
        FeaturesMessage(MakeMusic(30, 7))},
       "max_music_frames"},
      {"fewer frames than declared",
       {with(FeatureOptions(), [](auto& o) { o.set_music_frames(10); }),
        FeaturesMessage(MakeMusic(4, 8))},
       "declared 10"},
      {"too little music",
       {OptionsMessage(FeatureOptions()), FeaturesMessage(MakeMusic(1, 9))},
       "at least 2"},
      {"no audio", {OptionsMessage(AudioOptions())}, "without any audio"},
      {"undecodable audio", {OptionsMessage(AudioOptions()), AudioMessage(garbage)}, "audio input"},
      {"audio too long", audio_stream(this->env().audio), "audio input"},
      {"audio too large",
       {OptionsMessage(AudioOptions()), AudioMessage(std::string(60 << 10, 'a')),
        AudioMessage(std::string(60 << 10, 'a')), AudioMessage(std::string(60 << 10, 'a')),
        AudioMessage(std::string(60 << 10, 'a')), AudioMessage(std::string(60 << 10, 'a'))},
       "max_audio_bytes"},
  };
  for (const Case& c : cases) {
    const grpc::Status status = RunGenerate(server->stub(), c.messages);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << c.name << ": " << status.error_message();
    EXPECT_NE(status.error_message().find(c.mentions), std::string::npos)
        << c.name << ": '" << status.error_message() << "' does not mention '" << c.mentions << "'";
  }
  // The unary and server-streaming RPCs validate too.
  auto empty_file = server->client().StartGenerateFromAudio({}, "");
  EXPECT_EQ(server->client().Collect(*empty_file).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto large_file = server->client().StartGenerateFromAudio({}, std::string(300 << 10, 'a'));
  absl::Status large = server->client().Collect(*large_file).status();
  EXPECT_EQ(large.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(large.message().find("max_audio_bytes"), std::string::npos) << large;
  absl::Status no_audio =
      server->client().ExtractFeatures("", v1::FEATURE_PROFILE_7_5_FPS).status();
  EXPECT_EQ(no_audio.code(), absl::StatusCode::kInvalidArgument);
  absl::Status bad_profile =
      server->client()
          .ExtractFeatures(this->env().audio, static_cast<v1::FeatureProfile>(7))
          .status();
  EXPECT_EQ(bad_profile.code(), absl::StatusCode::kInvalidArgument);

  // Nothing leaked, and a good stream still works.
  service::Admission& admission = server->server().context().admission();
  EXPECT_TRUE(WaitUntil([&] { return admission.active() == 0 && admission.queued() == 0; }));
  const std::vector<float> music = MakeMusic(12, 10);
  auto good = server->client().StartGenerate({}, MusicInput::Features(music));
  absl::StatusOr<GenerationResult> result = server->client().Collect(*good);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->codes_up, Offline(this->env(), music).codes.up);
}

TYPED_TEST(ServiceGrpcTest, DeadlinesAreHonouredWhileGeneratingAndWhileQueued) {
  auto server = this->Start([](service::ServerConfig& c) {
    c.max_active_streams = 1;
    c.max_queued_streams = 2;
  });
  ASSERT_NE(server, nullptr);
  service::Admission& admission = server->server().context().admission();
  // The client sees DEADLINE_EXCEEDED from its own timer. The server counts the stream as
  // deadline_exceeded when the client's cancellation reaches it at most 250 ms before its own
  // copy of the deadline (generate_reactor.cc, EndedByDeadline), which trails the client's by the
  // delay of the call's headers, itself less than the time until the stream was admitted. So a
  // stream admitted within 200 ms must count as deadline_exceeded; on a loaded machine (or a
  // sanitizer build) a later one may count as cancelled instead.
  int admitted_promptly = 0;
  auto admitted_within_200ms = [](std::chrono::steady_clock::time_point start) {
    return std::chrono::steady_clock::now() - start < 200ms;
  };
  {
    const auto start = std::chrono::steady_clock::now();
    ManualStream generating(server->client().channel(), absl::Milliseconds(400));
    ASSERT_TRUE(generating.SendOptions(FeatureOptions()));
    if (WaitUntil([&] { return admission.active() == 1; }, 200ms) && admitted_within_200ms(start)) {
      ++admitted_promptly;
    }
    ASSERT_TRUE(generating.SendFeatures(MakeMusic(5, 1)));
    EXPECT_EQ(generating.Finish().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  }
  ASSERT_TRUE(WaitUntil([&] { return admission.active() == 0; }));

  const std::vector<float> music = MakeMusic(10, 2);
  ManualStream holder(server->client().channel());
  ASSERT_TRUE(holder.SendOptions(FeatureOptions()));
  ASSERT_TRUE(
      holder.SendFeatures(std::vector<float>(music.begin(), music.begin() + 3 * kMusicFeatureDim)));
  ASSERT_TRUE(WaitUntil([&] { return admission.active() == 1; }));
  {
    const auto start = std::chrono::steady_clock::now();
    ManualStream queued(server->client().channel(), absl::Milliseconds(400));
    ASSERT_TRUE(queued.SendOptions(FeatureOptions()));
    ASSERT_TRUE(WaitUntil([&] { return admission.queued() == 1; }));
    if (admitted_within_200ms(start)) ++admitted_promptly;
    EXPECT_EQ(queued.Finish().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  }
  EXPECT_TRUE(WaitUntil([&] { return admission.queued() == 0; }));
  ASSERT_TRUE(
      holder.SendFeatures(std::vector<float>(music.begin() + 3 * kMusicFeatureDim, music.end())));
  holder.CloseInput();
  ASSERT_TRUE(holder.Finish().ok());
  EXPECT_EQ(holder.result().codes_up, Offline(this->env(), music).codes.up);
  std::map<std::string, uint64_t> finished;
  EXPECT_TRUE(WaitUntil([&] {
    finished = server->server().context().metrics().streams_finished.Snapshot();
    return finished["deadline_exceeded"] + finished["cancelled"] == 2;
  }));
  EXPECT_GE(finished["deadline_exceeded"], static_cast<uint64_t>(admitted_promptly))
      << admitted_promptly << " of the 2 streams were admitted within 200 ms";
}

TYPED_TEST(ServiceGrpcTest, ASlowReaderPausesItsOwnStreamAndDoesNotStallOthers) {
  auto server = this->Start([](service::ServerConfig& c) { c.outbox_messages = 4; });
  ASSERT_NE(server, nullptr);
  const std::vector<float> slow_music = MakeMusic(600, 1);
  ManualStream slow(server->NewChannel(/*small_receive_window=*/true), absl::InfiniteDuration(),
                    /*start_reading=*/false);
  ASSERT_TRUE(slow.SendOptions(FeatureOptions()));
  ASSERT_TRUE(slow.SendFeatures(slow_music, 50));
  slow.CloseInput();
  ASSERT_TRUE(
      WaitUntil([&] { return server->server().context().scheduler_stats().paused == 1; }, 60s))
      << "the unread stream never paused";

  for (int i = 0; i < 2; ++i) {
    const std::vector<float> music = MakeMusic(40, 10 + i);
    auto stream = server->client().StartGenerate({}, MusicInput::Features(music));
    absl::StatusOr<GenerationResult> result = server->client().Collect(*stream);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->codes_up, Offline(this->env(), music).codes.up);
  }
  EXPECT_EQ(server->server().context().scheduler_stats().paused, 1);  // still paused, still waiting
  slow.StartReading();
  ASSERT_TRUE(slow.Finish().ok());
  const OfflineResult offline = Offline(this->env(), slow_music);
  EXPECT_EQ(slow.result().codes_up, offline.codes.up);
  EXPECT_TRUE(JointsNear(slow.result().joints, offline.joints, this->tolerance()));
}

TYPED_TEST(ServiceGrpcTest, GracefulShutdownFinishesInFlightStreams) {
  auto server = this->Start([](service::ServerConfig& c) { c.drain_timeout = absl::Seconds(30); });
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(30, 4);
  ManualStream in_flight(server->client().channel());
  ASSERT_TRUE(in_flight.SendOptions(FeatureOptions()));
  ASSERT_TRUE(in_flight.SendFeatures(
      std::vector<float>(music.begin(), music.begin() + 10 * kMusicFeatureDim)));
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 1; }));

  std::atomic<bool> drained{false};
  std::atomic<bool> drain_returned{false};
  std::thread drainer([&] {
    drained = server->server().Drain();
    drain_returned = true;
  });
  ASSERT_TRUE(WaitUntil([&] { return !server->server().serving(); }));
  absl::StatusOr<bool> health = server->client().CheckHealth();
  ASSERT_TRUE(health.ok()) << health.status();
  EXPECT_FALSE(*health);
  auto refused = server->client().StartGenerate({}, MusicInput::Features(music));
  EXPECT_EQ(server->client().Collect(*refused).status().code(), absl::StatusCode::kUnavailable);
  EXPECT_FALSE(drain_returned);

  ASSERT_TRUE(in_flight.SendFeatures(
      std::vector<float>(music.begin() + 10 * kMusicFeatureDim, music.end())));
  in_flight.CloseInput();
  ASSERT_TRUE(in_flight.Finish().ok());
  EXPECT_EQ(in_flight.result().codes_up, Offline(this->env(), music).codes.up);
  drainer.join();
  EXPECT_TRUE(drained);
}

TYPED_TEST(ServiceGrpcTest, DrainTimeoutCancelsStragglers) {
  auto server =
      this->Start([](service::ServerConfig& c) { c.drain_timeout = absl::Milliseconds(300); });
  ASSERT_NE(server, nullptr);
  ManualStream straggler(server->client().channel());
  ASSERT_TRUE(straggler.SendOptions(FeatureOptions()));
  ASSERT_TRUE(straggler.SendFeatures(MakeMusic(4, 1)));
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 1; }));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(server->server().Drain());
  EXPECT_LT(std::chrono::steady_clock::now() - start, 10s);
  EXPECT_FALSE(straggler.Finish().ok());
}

TYPED_TEST(ServiceGrpcTest, HealthAndReflectionAnswer) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(server->client().CheckHealth(""), absl::StatusOr<bool>(true));
  EXPECT_EQ(server->client().CheckHealth("bailando.v1.DanceService"), absl::StatusOr<bool>(true));
  EXPECT_EQ(server->client().CheckHealth("no.such.Service").status().code(),
            absl::StatusCode::kNotFound);

  absl::StatusOr<std::vector<std::string>> services =
      ReflectionListServices(server->client().channel());
  ASSERT_TRUE(services.ok()) << services.status();
  const auto has = [&](const std::string& name) {
    return std::find(services->begin(), services->end(), name) != services->end();
  };
  EXPECT_TRUE(has("bailando.v1.DanceService"));
  EXPECT_TRUE(has("grpc.health.v1.Health"));
  absl::StatusOr<std::vector<std::string>> files =
      ReflectionFileContainingSymbol(server->client().channel(), "bailando.v1.DanceService");
  ASSERT_TRUE(files.ok()) << files.status();
  ASSERT_FALSE(files->empty());
  EXPECT_NE(files->front().find("bailando/v1/dance.proto"), std::string::npos) << files->front();
  EXPECT_NE(files->front().find("DanceService.Generate"), std::string::npos) << files->front();
}

TYPED_TEST(ServiceGrpcTest, ReflectionCanBeTurnedOff) {
  auto server = this->Start([](service::ServerConfig& c) { c.reflection = false; });
  ASSERT_NE(server, nullptr);
  EXPECT_THAT(ReflectionListServices(server->client().channel()),
              StatusIs(absl::StatusCode::kUnimplemented));
  EXPECT_EQ(server->client().CheckHealth(""), absl::StatusOr<bool>(true));
}

TYPED_TEST(ServiceGrpcTest, NotServingWhileTheModelLoads) {
  auto gate = std::make_shared<LoadGate>();
  service::ModelBackend backend = this->env().backend;
  backend.load_model = [inner = this->env().backend.load_model, gate](const std::string& dir,
                                                                      const LoadOptions& options) {
    gate->Wait();
    return inner(dir, options);
  };
  auto server = TestServer::Start(this->env(), {}, &backend, /*wait_for_model=*/false);
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(server->client().CheckHealth(), absl::StatusOr<bool>(false));
  EXPECT_EQ(HttpGet(server->server().metrics_port(), "/healthz").first, 503);
  auto stream = server->client().StartGenerate({}, MusicInput::Features(MakeMusic(4, 1)));
  absl::Status loading = server->client().Collect(*stream).status();
  // "Retry soon": UNAVAILABLE, as for a draining server, with a message that says so.
  EXPECT_EQ(loading.code(), absl::StatusCode::kUnavailable) << loading;
  EXPECT_NE(loading.message().find("still loading"), std::string::npos);
  EXPECT_NE(loading.message().find("retry"), std::string::npos) << loading;
  EXPECT_EQ(server->client().GetModelInfo().status().code(), absl::StatusCode::kUnavailable);
  gate->Open();
  ASSERT_TRUE(server->server().WaitForModel(absl::Seconds(120)).ok());
  EXPECT_EQ(server->client().CheckHealth(), absl::StatusOr<bool>(true));
  EXPECT_EQ(HttpGet(server->server().metrics_port(), "/healthz").first, 200);
}

TYPED_TEST(ServiceGrpcTest, GetModelInfoDescribesTheModelAndLimits) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  absl::StatusOr<v1::GetModelInfoResponse> info = server->client().GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  const ModelInfo& expected = this->env().reference->info();
  EXPECT_EQ(info->name(), expected.name);
  EXPECT_EQ(info->codebook_size_up(), expected.codebook_size_up);
  EXPECT_EQ(info->codebook_size_down(), expected.codebook_size_down);
  EXPECT_EQ(info->block_size(), expected.block_size);
  EXPECT_EQ(info->decode_context_codes(), this->env().reference->decode_context_codes());
  EXPECT_EQ(info->joint_names_size(), 24);
  EXPECT_EQ(info->limits().max_active_streams(), 32);
  EXPECT_EQ(info->limits().max_streams_per_token(), 32);
  EXPECT_FALSE(info->server_version().empty());
  EXPECT_EQ(info->precision(), "fp32");  // the default
  EXPECT_EQ(info->precision(), model::PrecisionName(expected.precision));
  EXPECT_EQ(info->precision_fallback_reason(), "");
}

TYPED_TEST(ServiceGrpcTest, MetricsEndpointReportsStreams) {
  auto server = this->Start();
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(20, 6);
  auto stream = server->client().StartGenerate({}, MusicInput::Features(music));
  ASSERT_TRUE(server->client().Collect(*stream).ok());
  client::SendOptions undeclared;
  undeclared.declare_frame_count = false;  // so that the stream starts, then fails at its end
  auto rejected =
      server->client().StartGenerate({}, MusicInput::Features(MakeMusic(1, 1)), undeclared);
  ASSERT_FALSE(server->client().Collect(*rejected).ok());
  ASSERT_TRUE(WaitUntil([&] {
    return server->server().context().metrics().streams_finished.Snapshot()["invalid_argument"] ==
           1;
  }));
  const auto [code, body] = HttpGet(server->server().metrics_port(), "/metrics");
  ASSERT_EQ(code, 200);
  for (const char* line :
       {"bailando_active_streams 0", "bailando_queued_streams 0", "bailando_serving 1",
        "bailando_streams_finished_total{result=\"ok\"} 1",
        "bailando_streams_finished_total{result=\"invalid_argument\"} 1",
        "bailando_frames_generated_total 160", "bailando_codes_generated_total 19",
        "bailando_step_seconds_count", "bailando_batch_size_bucket{le=\"1\"}",
        "bailando_time_to_first_frame_seconds_count 1", "bailando_cancellations_total 0"}) {
    EXPECT_NE(body.find(line), std::string::npos) << line << "\n" << body;
  }
}

// Over gRPC, the tiny model reproduces the original Bailando code's greedy sampling: the
// reference music has its first frame dropped already, which a stream's start codes stand for.
TEST(TinyModelServiceTest, StreamReproducesTheReferenceImplementation) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  std::vector<float> music(kMusicFeatureDim, 0.0f);  // m[0]: stands for the start codes, never read
  ASSERT_OK_AND_ASSIGN(const NpyArray conditioning, ReadTestNpy("bailando-tiny/music.npy"));
  const std::vector<float> conditioning_values = conditioning.ToFloat();
  music.insert(music.end(), conditioning_values.begin(), conditioning_values.end());
  ASSERT_OK_AND_ASSIGN(const NpyArray first_codes, ReadTestNpy("bailando-tiny/first_codes.npy"));
  const std::vector<int64_t> first = first_codes.ToInt64().value_or(std::vector<int64_t>{0, 0});
  for (const auto& [shift, prefix] :
       {std::pair<int, std::string>{0, "greedy_"}, {15, "greedy_shift15_"}}) {
    SCOPED_TRACE(prefix);
    v1::GenerateOptions options;
    options.set_start_code_up(first[0]);
    options.set_start_code_down(first[1]);
    options.set_shift(shift);
    auto stream = server->client().StartGenerate(options, MusicInput::Features(music));
    absl::StatusOr<GenerationResult> result = server->client().Collect(*stream);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_OK_AND_ASSIGN(const NpyArray up,
                         ReadTestNpy("bailando-tiny/" + prefix + "codes_up.npy"));
    ASSERT_OK_AND_ASSIGN(const NpyArray down,
                         ReadTestNpy("bailando-tiny/" + prefix + "codes_down.npy"));
    ASSERT_OK_AND_ASSIGN(const NpyArray joints,
                         ReadTestNpy("bailando-tiny/" + prefix + "joints.npy"));
    EXPECT_EQ(result->codes_up, up.ToInt64().value_or(std::vector<int64_t>{}));
    EXPECT_EQ(result->codes_down, down.ToInt64().value_or(std::vector<int64_t>{}));
    EXPECT_TRUE(JointsNear(result->joints, joints.ToFloat(), 1e-4));
  }
}

// With OutputOptions.rotations the stream carries, chunk by chunk, exactly what `bailando
// export --model` makes of the same joints offline (the inverse kinematics continues across
// chunks), on the skeleton the header and GetModelInfo announce; low-latency chunks too.
TEST(TinyModelServiceTest, StreamedRotationsEqualTheOfflineExport) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const motion::RestSkeleton& skeleton = env->reference->info().rest_skeleton;
  ASSERT_OK_AND_ASSIGN(const v1::GetModelInfoResponse info, server->client().GetModelInfo());
  ASSERT_EQ(info.skeleton().rest_offsets_size(), kNumJoints * 3);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_EQ(info.skeleton().parents(j), kSmplParents[j]);
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(info.skeleton().rest_offsets(3 * j + c),
                static_cast<float>(skeleton.offsets[j][c]));
    }
  }
  for (bool low_latency : {false, true}) {
    SCOPED_TRACE(low_latency ? "low latency" : "exact");
    v1::GenerateOptions options;
    options.mutable_output()->set_rotations(true);
    if (low_latency) options.set_latency_mode(v1::LATENCY_MODE_LOW);
    auto stream = server->client().StartGenerate(options, MusicInput::Features(MakeMusic(30, 3)));
    ASSERT_OK_AND_ASSIGN(const GenerationResult result, server->client().Collect(*stream));
    const int64_t frames = result.frames();
    ASSERT_GT(frames, 0);
    EXPECT_EQ(result.header.skeleton().quaternion_order(), "x,y,z,w");
    ASSERT_EQ(result.local_rotations.size(), static_cast<size_t>(frames * kNumJoints * 4));
    motion::InverseKinematics offline(skeleton);
    ASSERT_OK_AND_ASSIGN(const motion::MotionFrames expected,
                         offline.Convert(result.joints, frames));
    EXPECT_EQ(result.local_rotations, expected.local_rotations) << "bit for bit";
    EXPECT_EQ(result.root_positions, expected.root_positions);
  }
}

// OutputOptions.cleanup and foot_contacts: the stream carries, chunk by chunk, exactly what the
// offline cleaner (`bailando generate/export --cleanup`) makes of the whole dance's generated
// joints, in both latency modes; the header says which cleanup served. A cleanup the enum does not
// have is INVALID_ARGUMENT naming the field, for Generate and ExportDance.
TEST(TinyModelServiceTest, StreamedCleanupEqualsTheOfflineCleaner) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const motion::RestSkeleton& skeleton = env->reference->info().rest_skeleton;
  const std::vector<float> music = MakeMusic(40, 9);
  for (bool low_latency : {false, true}) {
    SCOPED_TRACE(low_latency ? "low latency" : "exact");
    v1::GenerateOptions plain;
    if (low_latency) plain.set_latency_mode(v1::LATENCY_MODE_LOW);
    auto raw_stream = server->client().StartGenerate(plain, MusicInput::Features(music));
    ASSERT_OK_AND_ASSIGN(const GenerationResult raw, server->client().Collect(*raw_stream));
    EXPECT_EQ(raw.header.cleanup(), v1::MOTION_CLEANUP_NONE);
    EXPECT_TRUE(raw.foot_contacts.empty());
    for (v1::MotionCleanup cleanup :
         {v1::MOTION_CLEANUP_NONE, v1::MOTION_CLEANUP_RIGID, v1::MOTION_CLEANUP_FOOT_LOCK}) {
      SCOPED_TRACE(v1::MotionCleanup_Name(cleanup));
      v1::GenerateOptions options = plain;
      options.mutable_output()->set_cleanup(cleanup);
      options.mutable_output()->set_rotations(true);
      options.mutable_output()->set_foot_contacts(true);
      auto stream = server->client().StartGenerate(options, MusicInput::Features(music));
      ASSERT_OK_AND_ASSIGN(const GenerationResult result, server->client().Collect(*stream));
      EXPECT_EQ(result.header.cleanup(), cleanup);
      ASSERT_EQ(result.frames(), raw.frames());
      motion::MotionCleaner::Outputs outputs;
      outputs.rotations = true;
      outputs.foot_contacts = true;
      motion::MotionCleaner offline(skeleton, service::CleanupFromProto(cleanup, "cleanup").value(),
                                    outputs, kDanceFps);
      ASSERT_OK_AND_ASSIGN(const motion::CleanedMotion expected,
                           offline.Convert(raw.joints, raw.frames()));
      EXPECT_EQ(result.joints, expected.joints) << "bit for bit";
      EXPECT_EQ(result.local_rotations, expected.rotations->local_rotations);
      EXPECT_EQ(result.root_positions, expected.rotations->root_positions);
      EXPECT_EQ(result.foot_contacts,
                std::vector<int32_t>(expected.foot_contacts.begin(), expected.foot_contacts.end()));
      ASSERT_EQ(result.foot_contacts.size(), static_cast<size_t>(result.frames() * 4));
      if (cleanup != v1::MOTION_CLEANUP_NONE) {
        // The tiny model's random weights stretch the bones; the cleaned joints do not.
        EXPECT_NE(result.joints, raw.joints);
        motion::MotionFrames rotations;
        rotations.num_frames = result.frames();
        rotations.local_rotations = result.local_rotations;
        rotations.root_positions = result.root_positions;
        EXPECT_LT(motion::MeasurePositionError(motion::ForwardKinematics(skeleton, rotations),
                                               result.joints)
                      .max_mm,
                  1e-3);
      } else {
        EXPECT_EQ(result.joints, raw.joints);
      }
    }
  }
  v1::GenerateOptions bad;
  bad.mutable_output()->set_cleanup(static_cast<v1::MotionCleanup>(9));
  auto stream = server->client().StartGenerate(bad, MusicInput::Features(music));
  EXPECT_THAT(server->client().Collect(*stream),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       ::testing::HasSubstr("options.output.cleanup = 9")));
  v1::ExportDanceRequest bad_export;
  bad_export.set_format(v1::DANCE_FILE_FORMAT_BVH);
  bad_export.set_cleanup(static_cast<v1::MotionCleanup>(9));
  bad_export.mutable_codes()->add_up(1);
  bad_export.mutable_codes()->add_down(1);
  EXPECT_THAT(server->client().ExportDance(bad_export),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("cleanup = 9")));
}

// ExportDance with a cleanup writes the file of the cleaned joints, and reports their forward
// kinematics error, which RIGID makes 0.
TEST(TinyModelServiceTest, ExportDanceAppliesTheCleanup) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  auto stream = server->client().StartGenerate({}, MusicInput::Features(MakeMusic(30, 5)));
  ASSERT_OK_AND_ASSIGN(const GenerationResult dance, server->client().Collect(*stream));
  const motion::RestSkeleton& skeleton = env->reference->info().rest_skeleton;
  for (v1::MotionCleanup cleanup : {v1::MOTION_CLEANUP_RIGID, v1::MOTION_CLEANUP_FOOT_LOCK}) {
    SCOPED_TRACE(v1::MotionCleanup_Name(cleanup));
    v1::ExportDanceRequest request;
    request.set_format(v1::DANCE_FILE_FORMAT_BVH);
    request.set_cleanup(cleanup);
    request.mutable_joints()->mutable_values()->Assign(dance.joints.begin(), dance.joints.end());
    ASSERT_OK_AND_ASSIGN(const v1::ExportDanceResponse response,
                         server->client().ExportDance(request));
    motion::MotionCleaner::Outputs outputs;
    outputs.rotations = true;
    motion::MotionCleaner offline(skeleton, service::CleanupFromProto(cleanup, "cleanup").value(),
                                  outputs, kDanceFps);
    ASSERT_OK_AND_ASSIGN(const motion::CleanedMotion cleaned,
                         offline.Convert(dance.joints, dance.frames()));
    EXPECT_EQ(response.data(), motion::DanceFileBytes(motion::DanceFileFormat::kBvh, skeleton,
                                                      *cleaned.rotations, kDanceFps)
                                   .value_or("failed"));
    EXPECT_LT(response.fk_max_error_mm(), 1e-3);
  }
}

// A sampled dance over gRPC equals the offline generator's with the same options and seed, in
// both latency modes and while other streams are batched with it; bad sampling options are
// INVALID_ARGUMENT naming the option.
TEST(TinyModelServiceTest, SampledStreamsEqualOfflineGeneration) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(40, 11);
  struct Case {
    float temperature;
    int top_k;
    float top_p;
    uint64_t seed;
    bool low_latency;
  };
  const std::vector<Case> cases = {{1.0f, 0, 0.9f, 7, false},
                                   {1.0f, 0, 0.9f, 7, true},
                                   {0.7f, 12, 0.0f, 123456789012345ull, false},
                                   {0.0f, 0, 0.0f, 0, true}};
  std::vector<std::unique_ptr<client::GenerateStream>> streams;
  for (const Case& c : cases) {
    v1::GenerateOptions options;
    options.set_temperature(c.temperature);
    options.set_top_k(c.top_k);
    if (c.top_p != 0) options.set_top_p(c.top_p);  // 0 here: left unset (= 1)
    options.set_seed(c.seed);
    if (c.low_latency) options.set_latency_mode(v1::LATENCY_MODE_LOW);
    streams.push_back(server->client().StartGenerate(options, MusicInput::Features(music)));
  }
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(i);
    ASSERT_OK_AND_ASSIGN(const GenerationResult result, server->client().Collect(*streams[i]));
    SessionOptions offline;
    offline.sampling.temperature = cases[i].temperature;
    offline.sampling.top_k = cases[i].top_k;
    offline.sampling.top_p = cases[i].top_p == 0 ? 1.0 : cases[i].top_p;
    offline.sampling.seed = cases[i].seed;
    ASSERT_OK_AND_ASSIGN(const DanceCodes expected, env->reference->Generate(music, 40, offline));
    EXPECT_EQ(result.codes_up, expected.up);
    EXPECT_EQ(result.codes_down, expected.down);
    EXPECT_EQ(result.header.seed(), cases[i].seed);
    EXPECT_FLOAT_EQ(result.header.temperature(), cases[i].temperature);
  }
  for (const auto& [field, value] : std::vector<std::pair<std::string, float>>{
           {"temperature", -1.0f}, {"top_p", 1.5f}, {"top_p", 0.0f}}) {  // set 0 is not unset
    v1::GenerateOptions bad;
    if (field == "temperature") bad.set_temperature(value);
    if (field == "top_p") {
      bad.set_temperature(1);
      bad.set_top_p(value);
    }
    auto stream = server->client().StartGenerate(bad, MusicInput::Features(music));
    EXPECT_THAT(server->client().Collect(*stream),
                StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr(field)));
  }
}

// A wrong field comes back with its path as a google.rpc.BadRequest in the error details, for
// stream options and ExportDance requests alike.
TEST(TinyModelServiceTest, AWrongFieldIsNamedInTheErrorDetails) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  v1::GenerateOptions options;
  options.set_shift(100000);
  auto stream = server->client().StartGenerate(options, MusicInput::Features(MakeMusic(20, 3)));
  const absl::Status status = server->client().Collect(*stream).status();
  ASSERT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
  std::vector<rpc::FieldViolation> violations = rpc::FieldViolations(status);
  ASSERT_EQ(violations.size(), 1u) << status;
  EXPECT_EQ(violations[0].field, "options.shift");
  EXPECT_THAT(violations[0].description, ::testing::HasSubstr("options.shift = 100000"));

  v1::GenerateOptions sampled;
  sampled.set_temperature(1);
  sampled.set_top_p(0);  // set to 0 is refused; unset would be 1
  stream = server->client().StartGenerate(sampled, MusicInput::Features(MakeMusic(20, 3)));
  violations = rpc::FieldViolations(server->client().Collect(*stream).status());
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].field, "options.top_p");

  v1::ExportDanceRequest request;
  request.set_format(v1::DANCE_FILE_FORMAT_BVH);
  request.mutable_codes()->add_up(0);
  request.mutable_codes()->add_down(1 << 20);  // outside the codebook
  const absl::StatusOr<v1::ExportDanceResponse> exported = server->client().ExportDance(request);
  ASSERT_EQ(exported.status().code(), absl::StatusCode::kInvalidArgument) << exported.status();
  violations = rpc::FieldViolations(exported.status());
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_EQ(violations[0].field, "codes.down");
}

// A sampled stream without a seed gets one drawn by the server, reported in the header: asking
// again with that seed gives the same dance, and two unseeded streams get different seeds.
TEST(TinyModelServiceTest, AnUnsetSeedIsDrawnAndReported) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(40, 12);
  v1::GenerateOptions unseeded;
  unseeded.set_temperature(1);
  std::vector<GenerationResult> results;
  for (int i = 0; i < 2; ++i) {
    auto stream = server->client().StartGenerate(unseeded, MusicInput::Features(music));
    ASSERT_OK_AND_ASSIGN(GenerationResult result, server->client().Collect(*stream));
    results.push_back(std::move(result));
  }
  EXPECT_NE(results[0].header.seed(), results[1].header.seed());
  v1::GenerateOptions again = unseeded;
  again.set_seed(results[0].header.seed());
  auto stream = server->client().StartGenerate(again, MusicInput::Features(music));
  ASSERT_OK_AND_ASSIGN(const GenerationResult repeated, server->client().Collect(*stream));
  EXPECT_EQ(repeated.codes_up, results[0].codes_up);
  EXPECT_EQ(repeated.codes_down, results[0].codes_down);
  EXPECT_EQ(repeated.header.seed(), results[0].header.seed());
  // Seed 0 is a seed like any other, not "unset".
  v1::GenerateOptions zero = unseeded;
  zero.set_seed(0);
  auto zero_stream = server->client().StartGenerate(zero, MusicInput::Features(music));
  ASSERT_OK_AND_ASSIGN(const GenerationResult seeded_zero, server->client().Collect(*zero_stream));
  EXPECT_EQ(seeded_zero.header.seed(), 0u);
}

// ExportDance turns a streamed dance into the file `bailando export --model` writes offline: from
// the joints (BVH) or from the codes, which the served model decodes (GLB), byte for byte.
TEST(TinyModelServiceTest, ExportDanceWritesTheOfflineFile) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  auto stream = server->client().StartGenerate({}, MusicInput::Features(MakeMusic(30, 5)));
  ASSERT_OK_AND_ASSIGN(const GenerationResult dance, server->client().Collect(*stream));
  const motion::RestSkeleton& skeleton = env->reference->info().rest_skeleton;
  const auto offline_file = [&](motion::DanceFileFormat format,
                                const std::vector<float>& joints) -> std::string {
    motion::InverseKinematics ik(skeleton);
    const int64_t frames = static_cast<int64_t>(joints.size()) / kPoseChannels;
    absl::StatusOr<motion::MotionFrames> animation = ik.Convert(joints, frames);
    if (!animation.ok()) return "IK failed: " + animation.status().ToString();
    return motion::DanceFileBytes(format, skeleton, *animation, kDanceFps).value_or("failed");
  };

  v1::ExportDanceRequest from_joints;
  from_joints.set_format(v1::DANCE_FILE_FORMAT_BVH);
  from_joints.mutable_joints()->mutable_values()->Assign(dance.joints.begin(), dance.joints.end());
  ASSERT_OK_AND_ASSIGN(const v1::ExportDanceResponse bvh,
                       server->client().ExportDance(from_joints));
  EXPECT_EQ(bvh.format(), v1::DANCE_FILE_FORMAT_BVH);
  EXPECT_EQ(bvh.num_frames(), dance.frames());
  EXPECT_EQ(bvh.data(), offline_file(motion::DanceFileFormat::kBvh, dance.joints));
  EXPECT_TRUE(absl::StartsWith(bvh.data(), "HIERARCHY"));
  // The tiny model's weights are random, so its bones stretch: the reported error is the offline
  // forward-kinematics error of the same rotations, not a small number.
  {
    motion::InverseKinematics ik(skeleton);
    ASSERT_OK_AND_ASSIGN(const motion::MotionFrames animation,
                         ik.Convert(dance.joints, dance.frames()));
    const motion::PositionError error =
        motion::MeasurePositionError(motion::ForwardKinematics(skeleton, animation), dance.joints);
    EXPECT_EQ(bvh.fk_mean_error_mm(), error.mean_mm);
    EXPECT_EQ(bvh.fk_max_error_mm(), error.max_mm);
    EXPECT_GT(error.max_mm, 0);
  }

  v1::ExportDanceRequest from_codes;
  from_codes.set_format(v1::DANCE_FILE_FORMAT_GLB);
  from_codes.mutable_codes()->mutable_up()->Assign(dance.codes_up.begin(), dance.codes_up.end());
  from_codes.mutable_codes()->mutable_down()->Assign(dance.codes_down.begin(),
                                                     dance.codes_down.end());
  ASSERT_OK_AND_ASSIGN(const v1::ExportDanceResponse glb, server->client().ExportDance(from_codes));
  ASSERT_OK_AND_ASSIGN(const std::vector<float> decoded,
                       env->reference->DecodeJoints({dance.codes_up, dance.codes_down}));
  EXPECT_EQ(glb.num_frames(), dance.frames());
  EXPECT_EQ(glb.data(), offline_file(motion::DanceFileFormat::kGlb, decoded));
  EXPECT_TRUE(absl::StartsWith(glb.data(), "glTF"));
}

// Every malformed request is INVALID_ARGUMENT naming what is wrong, and the server goes on.
TEST(TinyModelServiceTest, ExportDanceRejectsMalformedRequests) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env, [](service::ServerConfig& c) { c.max_music_frames = 10; });
  ASSERT_NE(server, nullptr);
  const int64_t codebook = env->reference->info().codebook_size_up;
  struct Case {
    std::string name;
    std::function<void(v1::ExportDanceRequest&)> make;
    std::string message;
  };
  const auto joints = [](int64_t values, float value = 0.1f) {
    return [values, value](v1::ExportDanceRequest& r) {
      r.set_format(v1::DANCE_FILE_FORMAT_BVH);
      v1::DanceJoints* set = r.mutable_joints();  // set, even when empty
      for (int64_t i = 0; i < values; ++i) set->add_values(value);
    };
  };
  const auto codes = [](std::vector<int64_t> up, std::vector<int64_t> down) {
    return [up, down](v1::ExportDanceRequest& r) {
      r.set_format(v1::DANCE_FILE_FORMAT_GLB);
      r.mutable_codes()->mutable_up()->Assign(up.begin(), up.end());
      r.mutable_codes()->mutable_down()->Assign(down.begin(), down.end());
    };
  };
  const std::vector<Case> cases = {
      {"no format", [](v1::ExportDanceRequest& r) { r.mutable_joints()->add_values(0); },
       "format = 0"},
      {"nothing", [](v1::ExportDanceRequest& r) { r.set_format(v1::DANCE_FILE_FORMAT_BVH); },
       "neither joints nor codes"},
      {"empty joints", joints(0), "joints has 0 floats"},
      {"empty codes", codes({}, {}), "not empty"},
      {"ragged joints", joints(kPoseChannels + 1), "not a positive multiple of 72"},
      {"too many frames", joints(81 * kPoseChannels), "81 frames of joints exceed the limit of 80"},
      {"unequal codes", codes({1, 2}, {1}), "they must be equally long"},
      {"too many codes", codes(std::vector<int64_t>(11, 0), std::vector<int64_t>(11, 0)),
       "11 codes exceed the limit of 10"},
      {"code out of range", codes({0, codebook}, {0, 0}), absl::StrCat("codes.up[1] = ", codebook)},
      {"negative code", codes({0, 0}, {-1, 0}), "codes.down[0] = -1"},
      {"non-finite joints", joints(2 * kPoseChannels, std::numeric_limits<float>::quiet_NaN()),
       "joints"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    v1::ExportDanceRequest request;
    c.make(request);
    EXPECT_THAT(server->client().ExportDance(request),
                StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr(c.message)));
  }
  v1::ExportDanceRequest good;
  codes({1, 2}, {3, 4})(good);
  EXPECT_OK(server->client().ExportDance(good).status());
}

// An exception on a worker or featurizer thread (std::bad_alloc in a model step, an exception in
// the front end) fails that call only, with INTERNAL: its batch mates finish, and the server
// goes on serving.
TEST(FakeModelServiceTest, AnExceptionOnAWorkerThreadFailsOnlyItsStream) {
  std::shared_ptr<ServiceTestEnv> env = FakeEnvType::Get();
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  std::vector<float> throwing = MakeMusic(30, 21);
  throwing[10 * kMusicFeatureDim + 1] = kThrowValue;
  const std::vector<float> good = MakeMusic(30, 22);
  auto bad_stream = server->client().StartGenerate({}, MusicInput::Features(throwing));
  auto good_stream = server->client().StartGenerate({}, MusicInput::Features(good));
  EXPECT_THAT(server->client().Collect(*bad_stream),
              StatusIs(absl::StatusCode::kInternal, ::testing::HasSubstr("out of memory")));
  ASSERT_OK_AND_ASSIGN(const GenerationResult batch_mate, server->client().Collect(*good_stream));
  EXPECT_EQ(batch_mate.codes_up, Offline(*env, good).codes.up);

  auto throwing_audio = server->client().StartGenerate({}, MusicInput::Audio("THROW" + env->audio));
  EXPECT_THAT(server->client().Collect(*throwing_audio),
              StatusIs(absl::StatusCode::kInternal,
                       ::testing::HasSubstr("the music front end threw: fake front end")));
  EXPECT_THAT(server->client().ExtractFeatures("THROW" + env->audio, v1::FEATURE_PROFILE_7_5_FPS),
              StatusIs(absl::StatusCode::kInternal, ::testing::HasSubstr("threw")));

  auto after = server->client().StartGenerate({}, MusicInput::Features(good));
  ASSERT_OK_AND_ASSIGN(const GenerationResult again, server->client().Collect(*after));
  EXPECT_EQ(again.codes_up, batch_mate.codes_up);
  EXPECT_OK(server->client().ExtractFeatures(env->audio, v1::FEATURE_PROFILE_7_5_FPS).status());
}

// The decode cap reaches the real front end through the server: audio whose header announces
// more samples than --max_decoded_samples is refused before decoding, by stream, by whole file
// and by ExtractFeatures; GetModelInfo reports the limit.
TEST(TinyModelServiceTest, AudioOverTheDecodedSampleLimitIsRefused) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server =
      TestServer::Start(*env, [](service::ServerConfig& c) { c.max_decoded_samples = 1000; });
  ASSERT_NE(server, nullptr);
  ASSERT_OK_AND_ASSIGN(const v1::GetModelInfoResponse info, server->client().GetModelInfo());
  EXPECT_EQ(info.limits().max_decoded_samples(), 1000);
  const auto refused =
      StatusIs(absl::StatusCode::kInvalidArgument,
               ::testing::HasSubstr("(max_decoded_samples); refused before decoding"));
  auto streamed = server->client().StartGenerate({}, MusicInput::Audio(env->audio));
  EXPECT_THAT(server->client().Collect(*streamed), refused);
  auto whole = server->client().StartGenerateFromAudio({}, env->audio);
  EXPECT_THAT(server->client().Collect(*whole), refused);
  EXPECT_THAT(server->client().ExtractFeatures(env->audio, v1::FEATURE_PROFILE_7_5_FPS), refused);
}

// The time limits end what a client holds without a deadline of its own, free the slot at once
// and count the limit in bailando_timeouts_total; with max_active_streams 1 and no queue, the
// next stream then runs.
class TimeLimitTest : public ::testing::Test {
 protected:
  std::unique_ptr<TestServer> Start(const std::function<void(service::ServerConfig&)>& tweak) {
    return TestServer::Start(*FakeEnvType::Get(), [&](service::ServerConfig& c) {
      c.max_active_streams = 1;
      c.max_queued_streams = 0;
      tweak(c);
    });
  }
  static int64_t Timeouts(TestServer& server, const std::string& limit) {
    return static_cast<int64_t>(server.server().context().metrics().timeouts.Snapshot()[limit]);
  }
  // A normal stream runs to its end (the slot is free again). The worker that sees the stream
  // ended releases its slot, which can come just after the client has read the final status:
  // wait for that first (a slot that is never released fails here).
  static void ExpectTheNextStreamRuns(TestServer& server) {
    ASSERT_TRUE(WaitUntil([&] { return server.server().context().admission().active() == 0; },
                          std::chrono::milliseconds(5000)));
    const std::vector<float> music = MakeMusic(20, 77);
    auto stream = server.client().StartGenerate({}, MusicInput::Features(music));
    ASSERT_OK_AND_ASSIGN(const GenerationResult result, server.client().Collect(*stream));
    EXPECT_EQ(result.codes_up, Offline(*FakeEnvType::Get(), music).codes.up);
  }
};

TEST_F(TimeLimitTest, ACallWithoutOptionsEndsAfterOptionsTimeout) {
  auto server =
      Start([](service::ServerConfig& c) { c.options_timeout = absl::Milliseconds(300); });
  ASSERT_NE(server, nullptr);
  ManualStream silent(server->client().channel());
  const grpc::Status status = silent.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_NE(status.error_message().find("(options_timeout)"), std::string::npos)
      << status.error_message();
  EXPECT_EQ(Timeouts(*server, "options"), 1);
}

TEST_F(TimeLimitTest, AnOpenSilentInputEndsAfterIdleTimeoutAndFreesItsSlot) {
  auto server = Start([](service::ServerConfig& c) { c.idle_timeout = absl::Milliseconds(400); });
  ASSERT_NE(server, nullptr);
  ManualStream holder(server->client().channel());
  ASSERT_TRUE(holder.SendOptions(FeatureOptions()));
  ASSERT_TRUE(holder.SendFeatures(MakeMusic(4, 3)));  // then nothing, and no half-close
  const grpc::Status status = holder.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_NE(status.error_message().find("(idle_timeout)"), std::string::npos)
      << status.error_message();
  EXPECT_EQ(Timeouts(*server, "idle"), 1);
  ExpectTheNextStreamRuns(*server);
}

TEST_F(TimeLimitTest, AStreamThatKeepsSendingEndsAfterMaxStreamDuration) {
  auto server = Start([](service::ServerConfig& c) {
    c.max_stream_duration = absl::Milliseconds(600);
    c.idle_timeout = absl::Seconds(10);
  });
  ASSERT_NE(server, nullptr);
  ManualStream trickle(server->client().channel());
  ASSERT_TRUE(trickle.SendOptions(FeatureOptions()));
  const std::vector<float> frame = MakeMusic(1, 5);
  // One frame every 50 ms: never idle, but never done (stops when the server ends the call).
  for (int i = 0; i < 200 && trickle.SendFeatures(frame); ++i) std::this_thread::sleep_for(50ms);
  const grpc::Status status = trickle.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_NE(status.error_message().find("(max_stream_duration)"), std::string::npos)
      << status.error_message();
  EXPECT_EQ(Timeouts(*server, "duration"), 1);
  ExpectTheNextStreamRuns(*server);
}

TEST_F(TimeLimitTest, AClientThatDoesNotReadIsCancelledAfterWriteStallTimeout) {
  auto server = Start([](service::ServerConfig& c) {
    c.write_stall_timeout = absl::Milliseconds(500);
    c.outbox_messages = 2;
  });
  ASSERT_NE(server, nullptr);
  ManualStream deaf(server->NewChannel(/*small_receive_window=*/true), absl::InfiniteDuration(),
                    /*start_reading=*/false);
  ASSERT_TRUE(deaf.SendOptions(FeatureOptions()));
  ASSERT_TRUE(deaf.SendFeatures(MakeMusic(600, 6), 50));
  deaf.CloseInput();
  ASSERT_TRUE(WaitUntil([&] { return Timeouts(*server, "write_stall") == 1; }, 60s))
      << "the unread stream was never cancelled";
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 0; }));
  ExpectTheNextStreamRuns(*server);
  deaf.StartReading();
  EXPECT_FALSE(deaf.Finish().ok());
}

TEST_F(TimeLimitTest, CallsWaitingForOptionsAreCounted) {
  auto server = Start([](service::ServerConfig& c) { c.max_pending_calls = 2; });
  ASSERT_NE(server, nullptr);
  ManualStream first(server->client().channel()), second(server->client().channel());
  ASSERT_TRUE(WaitUntil([&] {
    return server->server().context().metrics().rejections.Snapshot()["pending_calls_full"] == 0 &&
           server->server().context().pending_calls() == 2;
  }));
  ManualStream third(server->client().channel());
  const grpc::Status status = third.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(status.error_message().find("(max_pending_calls)"), std::string::npos)
      << status.error_message();
  // Sending the options leaves the count: a new call is accepted again.
  ASSERT_TRUE(first.SendOptions(FeatureOptions()));
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().pending_calls() == 1; }));
  first.Cancel();
  second.Cancel();
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().pending_calls() == 0; }));
}

// The input budget bounds buffered bytes across calls: a call that would pass it gets
// RESOURCE_EXHAUSTED at once, the others go on, and the bytes come back when a call ends.
TEST(FakeModelServiceTest, BufferedInputHasOneBudgetAcrossCalls) {
  std::shared_ptr<ServiceTestEnv> env = FakeEnvType::Get();
  auto server = TestServer::Start(*env, [](service::ServerConfig& c) {
    c.max_buffered_bytes = 1 << 20;
    c.max_message_bytes = 1 << 20;
    c.max_audio_seconds = 3600;  // the fake front end makes a frame of every 64 bytes
  });
  ASSERT_NE(server, nullptr);
  service::MemoryBudget& budget = server->server().context().input_budget();
  const auto refused =
      StatusIs(absl::StatusCode::kResourceExhausted, ::testing::HasSubstr("(max_buffered_bytes)"));
  // Streamed audio: 700 KB held by an open stream; a second stream's 700 KB does not fit.
  const std::string audio = env->audio + std::string(700'000 - env->audio.size(), '\0');
  v1::GenerateOptions audio_options;
  audio_options.set_input(v1::INPUT_KIND_AUDIO);
  ManualStream holder(server->client().channel());
  ASSERT_TRUE(holder.SendOptions(audio_options));
  ASSERT_TRUE(holder.SendAudio(audio));
  ASSERT_TRUE(WaitUntil([&] { return budget.used() >= 700'000; }));
  auto second = server->client().StartGenerate({}, MusicInput::Audio(audio));
  EXPECT_THAT(server->client().Collect(*second), refused);
  // A whole file counts twice (the request and the featurizer's copy): 2 x 200 KB do not fit.
  auto whole = server->client().StartGenerateFromAudio({}, audio.substr(0, 200'000));
  EXPECT_THAT(server->client().Collect(*whole), refused);
  EXPECT_THAT(
      server->client().ExtractFeatures(audio.substr(0, 400'000), v1::FEATURE_PROFILE_7_5_FPS),
      refused);
  EXPECT_EQ(server->server().context().metrics().rejections.Snapshot()["memory_budget"], 3);
  // The holder leaves; its bytes come back and the refused requests fit.
  holder.Cancel();
  holder.Finish();
  ASSERT_TRUE(WaitUntil([&] { return budget.used() == 0; }));
  auto again = server->client().StartGenerateFromAudio({}, env->audio);
  EXPECT_OK(server->client().Collect(*again).status());
  EXPECT_OK(server->client()
                .ExtractFeatures(audio.substr(0, 400'000), v1::FEATURE_PROFILE_7_5_FPS)
                .status());
  ASSERT_TRUE(WaitUntil([&] { return budget.used() == 0; }));
}

// TLS, mTLS and bearer tokens (tests/data/tls: a test CA and certificates for localhost).
class SecureServiceTest : public ::testing::Test {
 protected:
  static std::string Tls(const std::string& file) { return TestDataPath("tls/" + file); }
  static std::unique_ptr<client::DanceClient> Client(TestServer& server,
                                                     const client::ChannelSecurity& security) {
    absl::StatusOr<std::unique_ptr<client::DanceClient>> c =
        client::DanceClient::Connect(absl::StrCat("localhost:", server.server().port()), security);
    EXPECT_OK(c.status());
    return c.ok() ? *std::move(c) : nullptr;
  }
  static client::ChannelSecurity TrustingTheTestCa() {
    client::ChannelSecurity security;
    security.tls = true;
    security.ca_file = Tls("ca.pem");
    return security;
  }
  static client::CallOptions Quick() {
    client::CallOptions call;
    call.deadline = absl::Seconds(10);
    return call;
  }
};

TEST_F(SecureServiceTest, ATlsServerSpeaksOnlyTls) {
  auto server = TestServer::Start(*FakeEnvType::Get(), [](service::ServerConfig& c) {
    c.tls_cert_file = Tls("server.pem");
    c.tls_key_file = Tls("server.key");
  });
  ASSERT_NE(server, nullptr);
  auto secure = Client(*server, TrustingTheTestCa());
  ASSERT_NE(secure, nullptr);
  EXPECT_OK(secure->GetModelInfo(Quick()).status());
  const std::vector<float> music = MakeMusic(20, 31);
  auto stream = secure->StartGenerate({}, MusicInput::Features(music), {}, Quick());
  ASSERT_OK_AND_ASSIGN(const GenerationResult result, secure->Collect(*stream));
  EXPECT_EQ(result.codes_up, Offline(*FakeEnvType::Get(), music).codes.up);
  // Plaintext, or TLS without trusting the test CA, does not get through.
  auto plain = Client(*server, {});
  EXPECT_THAT(plain->GetModelInfo(Quick()), StatusIs(absl::StatusCode::kUnavailable));
  client::ChannelSecurity system_roots;
  system_roots.tls = true;
  EXPECT_THAT(Client(*server, system_roots)->GetModelInfo(Quick()),
              StatusIs(absl::StatusCode::kUnavailable));
}

TEST_F(SecureServiceTest, MutualTlsNeedsAClientCertificateFromTheCa) {
  auto server = TestServer::Start(*FakeEnvType::Get(), [](service::ServerConfig& c) {
    c.tls_cert_file = Tls("server.pem");
    c.tls_key_file = Tls("server.key");
    c.tls_client_ca_file = Tls("ca.pem");
  });
  ASSERT_NE(server, nullptr);
  EXPECT_THAT(Client(*server, TrustingTheTestCa())->GetModelInfo(Quick()),
              StatusIs(absl::StatusCode::kUnavailable));
  client::ChannelSecurity with_cert = TrustingTheTestCa();
  with_cert.cert_file = Tls("client.pem");
  with_cert.key_file = Tls("client.key");
  EXPECT_OK(Client(*server, with_cert)->GetModelInfo(Quick()).status());
  // The server's own certificate is for serverAuth only, and the server does not accept it.
  client::ChannelSecurity wrong_cert = TrustingTheTestCa();
  wrong_cert.cert_file = Tls("server.pem");
  wrong_cert.key_file = Tls("server.key");
  EXPECT_THAT(Client(*server, wrong_cert)->GetModelInfo(Quick()),
              StatusIs(absl::StatusCode::kUnavailable));
}

TEST_F(SecureServiceTest, BearerTokensGuardEveryRpcButHealthAndRotateOnReload) {
  TempDir dir("auth-tokens");
  const std::string tokens = dir.File("tokens");
  const std::string first = "first-token-0123456789", second = "second-token-abcdefghij";
  ASSERT_OK(WriteFileAtomically(tokens, "# the test's tokens\n\n" + first + "\n"));
  auto server = TestServer::Start(*FakeEnvType::Get(),
                                  [&](service::ServerConfig& c) { c.auth_tokens_file = tokens; });
  ASSERT_NE(server, nullptr);
  client::DanceClient& c = server->client();
  client::CallOptions none = Quick(), wrong = Quick(), good = Quick();
  wrong.bearer_token = "not-the-token-at-all-000";
  good.bearer_token = first;
  const std::vector<float> music = MakeMusic(20, 32);
  v1::ExportDanceRequest export_request;
  export_request.set_format(v1::DANCE_FILE_FORMAT_BVH);
  export_request.mutable_joints()->mutable_values()->Resize(kPoseChannels, 0.1f);
  for (const client::CallOptions* call : {&none, &wrong}) {
    const auto refused = StatusIs(absl::StatusCode::kUnauthenticated);
    EXPECT_THAT(c.GetModelInfo(*call), refused);
    EXPECT_THAT(c.ExtractFeatures(FakeEnvType::Get()->audio, v1::FEATURE_PROFILE_7_5_FPS, *call),
                refused);
    EXPECT_THAT(c.ExportDance(export_request, *call), refused);
    auto stream = c.StartGenerate({}, MusicInput::Features(music), {}, *call);
    EXPECT_THAT(c.Collect(*stream), refused);
    auto whole = c.StartGenerateFromAudio({}, FakeEnvType::Get()->audio, *call);
    EXPECT_THAT(c.Collect(*whole), refused);
  }
  service::ServiceContext& context = server->server().context();
  EXPECT_EQ(context.metrics().rejections.Snapshot()["unauthenticated"], 10);
  EXPECT_EQ(context.metrics().streams_started.value(), 0) << "a refused call costs no slot";
  EXPECT_EQ(context.pending_calls(), 0);
  EXPECT_EQ(c.CheckHealth("", none), absl::StatusOr<bool>(true)) << "health stays open";

  EXPECT_OK(c.GetModelInfo(good).status());
  auto stream = c.StartGenerate({}, MusicInput::Features(music), {}, good);
  EXPECT_OK(c.Collect(*stream).status());

  // Rotation: the file now holds only the second token.
  ASSERT_OK(WriteFileAtomically(tokens, second + "\n"));
  ASSERT_OK(server->server().ReloadTokens());
  EXPECT_THAT(c.GetModelInfo(good), StatusIs(absl::StatusCode::kUnauthenticated));
  good.bearer_token = second;
  EXPECT_OK(c.GetModelInfo(good).status());
  // A broken file is refused and the tokens in use stay.
  ASSERT_OK(WriteFileAtomically(tokens, "short\n"));
  EXPECT_THAT(server->server().ReloadTokens(),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("line 1")));
  EXPECT_OK(c.GetModelInfo(good).status());
}

TEST_F(SecureServiceTest, BadSettingsStopTheStartCleanly) {
  TempDir dir("auth-bad");
  service::ServerConfig config;
  config.listen_address = "127.0.0.1:0";
  config.metrics_address = "";
  config.model_dir = "unused";
  config.auth_tokens_file = dir.File("missing");
  EXPECT_THAT(service::DanceServer::Start(config, FakeEnvType::Get()->backend),
              StatusIs(absl::StatusCode::kNotFound, ::testing::HasSubstr("missing")));
  config.auth_tokens_file = "";
  config.tls_cert_file = Tls("server.pem");
  EXPECT_THAT(service::DanceServer::Start(config, FakeEnvType::Get()->backend),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("tls_key_file")));
  // An address that cannot be bound fails the start cleanly too (no server to shut down).
  config.tls_cert_file = "";
  config.listen_address = "256.0.0.1:1";
  EXPECT_THAT(service::DanceServer::Start(config, FakeEnvType::Get()->backend),
              StatusIs(absl::StatusCode::kUnavailable, ::testing::HasSubstr("256.0.0.1:1")));
}

// A long extraction stops when its call is cancelled or its deadline passes (the fake front end
// takes a minute on "SLOW" audio, asking ExtractOptions::keep_going on the way): the single
// featurizer thread is free again for the next call, and a drain ends within its timeout.
TEST(FakeModelServiceTest, ALongExtractionStopsWhenItsCallEnds) {
  std::shared_ptr<ServiceTestEnv> env = FakeEnvType::Get();
  auto server = TestServer::Start(*env, [](service::ServerConfig& c) {
    c.featurize_threads = 1;
    c.drain_timeout = absl::Seconds(1);
  });
  ASSERT_NE(server, nullptr);
  client::CallOptions short_deadline, next;
  short_deadline.deadline = absl::Milliseconds(300);
  next.deadline = absl::Seconds(20);
  EXPECT_THAT(server->client().ExtractFeatures("SLOW" + env->audio, v1::FEATURE_PROFILE_7_5_FPS,
                                               short_deadline),
              StatusIs(absl::StatusCode::kDeadlineExceeded));
  EXPECT_OK(
      server->client().ExtractFeatures(env->audio, v1::FEATURE_PROFILE_7_5_FPS, next).status());
  // A stream's audio too: its cancel stops the extraction.
  auto slow_stream = server->client().StartGenerateFromAudio({}, "SLOW" + env->audio);
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 1; }));
  slow_stream->Cancel();
  EXPECT_FALSE(server->client().Collect(*slow_stream).ok());
  EXPECT_OK(
      server->client().ExtractFeatures(env->audio, v1::FEATURE_PROFILE_7_5_FPS, next).status());

  // Drain with an extraction running and no client deadline: the final shutdown cancels it.
  std::thread stuck([&] {
    EXPECT_FALSE(
        server->client().ExtractFeatures("SLOW" + env->audio, v1::FEATURE_PROFILE_7_5_FPS).ok());
  });
  std::this_thread::sleep_for(200ms);
  const auto start = std::chrono::steady_clock::now();
  server->server().Drain();
  server.reset();  // joins the featurizer thread
  EXPECT_LT(std::chrono::steady_clock::now() - start, 20s) << "the minute-long extraction ran on";
  stuck.join();
}

}  // namespace
}  // namespace bailando::testing
