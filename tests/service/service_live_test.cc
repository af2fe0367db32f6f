// Live (PCM) input over real gRPC on 127.0.0.1: the header sent at once, chunks of any size (also
// inside a sample), the tiny reference model's codes from a clip streamed at 4x real time
// against the offline run of the live front end, beats per chunk, bad formats and samples, the
// idle and live-duration limits, the live music limit, cancellation, the input budget, and the
// live metrics. The fake model's backend has the real live front end (fake_dance_model.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/audio/live_features.h"
#include "core/audio/music_features.h"
#include "service/scheduling/memory_budget.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/service/pcm_options.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::testing {
namespace {

using namespace std::chrono_literals;
using service::PcmOptions;

// float32 little-endian bytes (this machine is little-endian, as the wire format).
std::string F32Bytes(const std::vector<float>& samples) {
  std::string bytes(samples.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), samples.data(), bytes.size());
  return bytes;
}

std::string S16Bytes(const std::vector<int16_t>& samples) {
  std::string bytes(samples.size() * sizeof(int16_t), '\0');
  std::memcpy(bytes.data(), samples.data(), bytes.size());
  return bytes;
}

// Stereo s16 music: a decaying 220 Hz tone struck twice a second (120 bpm) on the left, a 330 Hz
// tone on the right; deterministic.
std::vector<int16_t> StereoClicks(int rate, double seconds) {
  const int64_t n = static_cast<int64_t>(seconds * rate);
  std::vector<int16_t> samples(static_cast<size_t>(2 * n));
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate;
    const double since_beat = std::fmod(t, 0.5);
    const double envelope = std::exp(-since_beat * 12);
    samples[2 * i] = static_cast<int16_t>(12000 * envelope * std::sin(2 * M_PI * 220 * t));
    samples[2 * i + 1] = static_cast<int16_t>(8000 * envelope * std::sin(2 * M_PI * 330 * t));
  }
  return samples;
}

// Sends `bytes` as AudioChunk messages of random sizes in [1, max_chunk] (so most chunks end
// inside a sample), pacing them so that the music arrives `speed` times faster than real time
// (`bytes_per_second` of music; speed 0 = no pacing). False when the server ended the call.
bool SendPcm(ManualStream& stream, const std::string& bytes, double bytes_per_second, double speed,
             size_t max_chunk, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> size(1, max_chunk);
  const auto start = std::chrono::steady_clock::now();
  for (size_t offset = 0; offset < bytes.size();) {
    const size_t n = std::min(size(rng), bytes.size() - offset);
    if (!stream.Send(AudioMessage(bytes.substr(offset, n)))) return false;
    offset += n;
    if (speed > 0) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(offset / bytes_per_second / speed)));
    }
  }
  return true;
}

// What the live front end makes of the whole input in one push (the reference of a stream).
MusicFeatures LiveFeaturesOf(const PcmFormat& format, const std::string& bytes) {
  MusicFeatures out;
  absl::StatusOr<std::unique_ptr<LiveFeatureExtractor>> extractor =
      LiveFeatureExtractor::Create(format, LiveFeatureOptions{.music_beats = true});
  EXPECT_TRUE(extractor.ok()) << extractor.status();
  if (!extractor.ok()) return out;
  std::vector<float> frames;
  EXPECT_OK((*extractor)
                ->PushBytes(absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(bytes.data()),
                                                bytes.size()),
                            &frames));
  EXPECT_OK((*extractor)->Finish(&frames));
  out.features.assign(frames.begin(), frames.end());
  out.num_frames = static_cast<int64_t>(frames.size() / kMusicFeatureDim);
  out.music_beats.tracked = true;
  out.music_beats.seconds = (*extractor)->beats();
  out.music_beats.bpm = (*extractor)->bpm();
  return out;
}

std::vector<float> ToFloat(const MusicFeatures& features) {
  return std::vector<float>(features.features.begin(), features.features.end());
}

bool HasHeader(ManualStream& stream) {
  for (const v1::GenerateResponse& r : stream.responses()) {
    if (r.has_header()) return true;
  }
  return false;
}

int64_t MotionChunks(const std::vector<v1::GenerateResponse>& responses) {
  return std::count_if(responses.begin(), responses.end(),
                       [](const v1::GenerateResponse& r) { return r.has_motion(); });
}

std::vector<double> ChunkBeats(const std::vector<v1::GenerateResponse>& responses) {
  std::vector<double> beats;
  for (const v1::GenerateResponse& r : responses) {
    if (r.has_motion()) {
      beats.insert(beats.end(), r.motion().beat_times_seconds().begin(),
                   r.motion().beat_times_seconds().end());
    }
  }
  return beats;
}

service::ServiceMetrics& Metrics(TestServer& server) { return server.server().context().metrics(); }

// ---- the tiny reference model ---------------------------------------------------------------

// A clip streamed live at about 4x real time, in random chunk sizes, gives exactly the codes the
// offline generator gives on the offline run of the live front end (`bailando features --online`),
// in both latency modes; exact mode's joints are the offline decode's. The header comes at once
// (before any sample), says live, and gives the front end's delay; the motion chunks carry the
// online beats, which the summary lists with the tempo.
TEST(TinyModelLiveTest, AClipStreamedAtFourTimesRealTimeGivesTheOfflineDance) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const std::string path = TestDataPath("audio/synth120.flac");  // 44.1 kHz stereo, 6.04 s, 120 bpm
  ASSERT_OK_AND_ASSIGN(const DecodedAudio decoded, DecodeAudioFile(path));
  ASSERT_EQ(decoded.sample_rate, 44100);
  ASSERT_OK_AND_ASSIGN(const MusicFeatures offline,
                       ExtractLiveFeaturesFromFile(path, AudioLimits{}, {.music_beats = true}));
  ASSERT_GE(offline.num_frames, 40);
  ASSERT_FALSE(offline.music_beats.seconds.empty()) << "a 120 bpm clip with no online beats";
  const OfflineResult expected = Offline(*env, ToFloat(offline));
  // The samples ExtractLiveFeaturesFromFile pushes: the decoder's mono float32 at 44.1 kHz.
  const std::string bytes = F32Bytes(decoded.samples);
  const double bytes_per_second = 44100.0 * sizeof(float);

  for (const v1::LatencyMode mode : {v1::LATENCY_MODE_EXACT, v1::LATENCY_MODE_LOW}) {
    SCOPED_TRACE(v1::LatencyMode_Name(mode));
    const uint64_t chunks_before = Metrics(*server).live_frame_latency_seconds.snapshot().count;
    ManualStream stream(server->client().channel(), absl::Seconds(120));
    v1::GenerateOptions options = PcmOptions(44100, 1, v1::PCM_ENCODING_F32LE);
    options.set_latency_mode(mode);
    ASSERT_TRUE(stream.SendOptions(options));
    ASSERT_TRUE(WaitUntil([&] { return HasHeader(stream); }, 10s))
        << "a live stream's header must not wait for samples";
    EXPECT_EQ(Metrics(*server).live_streams.load(), 1);
    ASSERT_TRUE(SendPcm(stream, bytes, bytes_per_second, /*speed=*/4, /*max_chunk=*/6000,
                        /*seed=*/static_cast<uint32_t>(mode)));
    stream.CloseInput();
    const grpc::Status status = stream.Finish();
    ASSERT_TRUE(status.ok()) << status.error_code() << ": " << status.error_message();
    const std::vector<v1::GenerateResponse> responses = stream.responses();
    const client::GenerationResult result = stream.result();

    EXPECT_TRUE(result.header.live());
    EXPECT_EQ(result.header.expected_frames(), 0);
    EXPECT_GT(result.header.feature_delay_seconds(), 0);
    EXPECT_EQ(result.header.feature_delay_seconds(), LiveFeatureDelaySeconds(44100));
    EXPECT_EQ(result.codes_up, expected.codes.up);
    EXPECT_EQ(result.codes_down, expected.codes.down);
    if (mode == v1::LATENCY_MODE_EXACT) {
      EXPECT_TRUE(JointsNear(result.joints, expected.joints, env->joint_relative_tolerance));
    }
    EXPECT_EQ(result.summary.music_frames(), offline.num_frames);
    EXPECT_EQ(result.summary.frames(), 8 * offline.num_frames);
    const std::vector<double> summary_beats(result.summary.beat_times_seconds().begin(),
                                            result.summary.beat_times_seconds().end());
    EXPECT_EQ(summary_beats, offline.music_beats.seconds);
    EXPECT_EQ(result.summary.bpm(), offline.music_beats.bpm);
    EXPECT_EQ(ChunkBeats(responses), summary_beats) << "each beat in exactly one motion chunk";
    EXPECT_GT(result.summary.timings().featurize_seconds(), 0);
    std::printf(
        "%s: the live front end took %.3f s for %.2f s of 44.1 kHz mono (%.2f ms per 20 ms)\n",
        v1::LatencyMode_Name(mode).c_str(), result.summary.timings().featurize_seconds(),
        decoded.samples.size() / 44100.0,
        1000 * result.summary.timings().featurize_seconds() /
            (decoded.samples.size() / 44100.0 / 0.02));
    // One latency observation per motion chunk, none negative.
    const service::Histogram::Snapshot latency =
        Metrics(*server).live_frame_latency_seconds.snapshot();
    EXPECT_EQ(static_cast<int64_t>(latency.count - chunks_before), MotionChunks(responses));
    EXPECT_GE(latency.sum, 0);
  }
  ASSERT_TRUE(WaitUntil([&] { return Metrics(*server).live_streams.load() == 0; }, 5s));
  const auto [code, body] = HttpGet(server->server().metrics_port(), "/metrics");
  ASSERT_EQ(code, 200);
  for (const std::string line :
       {"bailando_live_streams 0", "bailando_live_feature_delay_seconds_count 2",
        "bailando_live_frame_latency_seconds_bucket{le=\"0.01\"}"}) {
    EXPECT_NE(body.find(line), std::string::npos) << line << "\n" << body;
  }
}

// ---- the fake model (the real live front end) -----------------------------------------------

// Stereo s16 in chunks of 1 to 999 bytes (most end inside a 4-byte sample frame), unpaced: the
// same dance as the front end's features of the whole input in one push.
TEST(FakeModelLiveTest, ChunksThatSplitSamplesGiveTheSameDance) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const std::string bytes = S16Bytes(StereoClicks(48000, 3.0));
  PcmFormat format;
  format.sample_rate_hz = 48000;
  format.channels = 2;
  format.encoding = PcmEncoding::kS16Le;
  const MusicFeatures reference = LiveFeaturesOf(format, bytes);
  ASSERT_GE(reference.num_frames, 20);
  const OfflineResult expected = Offline(*env, ToFloat(reference));

  ManualStream stream(server->client().channel(), absl::Seconds(60));
  ASSERT_TRUE(stream.SendOptions(PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE)));
  ASSERT_TRUE(SendPcm(stream, bytes, 0, /*speed=*/0, /*max_chunk=*/999, /*seed=*/7));
  stream.CloseInput();
  const grpc::Status status = stream.Finish();
  ASSERT_TRUE(status.ok()) << status.error_code() << ": " << status.error_message();
  const client::GenerationResult result = stream.result();
  EXPECT_EQ(result.codes_up, expected.codes.up);
  EXPECT_EQ(result.codes_down, expected.codes.down);
  EXPECT_EQ(result.joints, expected.joints);  // the fake decoder is exact
  EXPECT_EQ(result.summary.music_frames(), reference.num_frames);
  const std::vector<double> beats(result.summary.beat_times_seconds().begin(),
                                  result.summary.beat_times_seconds().end());
  EXPECT_EQ(beats, reference.music_beats.seconds);
}

TEST(FakeModelLiveTest, ANonFiniteSampleEndsTheStreamWithInvalidArgument) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  for (const float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    SCOPED_TRACE(bad);
    std::vector<float> samples(16000, 0.25f);  // 1 s at 16 kHz mono
    samples[12345] = bad;
    ManualStream stream(server->client().channel(), absl::Seconds(30));
    ASSERT_TRUE(stream.SendOptions(PcmOptions(16000, 1, v1::PCM_ENCODING_F32LE)));
    SendPcm(stream, F32Bytes(samples), 0, 0, /*max_chunk=*/3001, /*seed=*/3);
    stream.CloseInput();
    const grpc::Status status = stream.Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    EXPECT_NE(status.error_message().find("(PCM input)"), std::string::npos)
        << status.error_message();
  }
  // The same samples, finite, are a valid stream (the refusal was the sample's).
  ManualStream stream(server->client().channel(), absl::Seconds(30));
  ASSERT_TRUE(stream.SendOptions(PcmOptions(16000, 1, v1::PCM_ENCODING_F32LE)));
  ASSERT_TRUE(SendPcm(stream, F32Bytes(std::vector<float>(16000, 0.25f)), 0, 0, 3001, 3));
  stream.CloseInput();
  const grpc::Status ok = stream.Finish();
  EXPECT_TRUE(ok.ok()) << ok.error_code() << ": " << ok.error_message();
}

TEST(FakeModelLiveTest, BadFormatsAndWrongPayloadsAreNamed) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  struct Case {
    v1::GenerateOptions options;
    std::string mentions;
  };
  v1::GenerateOptions no_format = PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE);
  no_format.clear_pcm();
  const std::vector<Case> cases = {
      {PcmOptions(4000, 2, v1::PCM_ENCODING_S16LE), "options.pcm.sample_rate_hz"},
      {PcmOptions(48000, 9, v1::PCM_ENCODING_S16LE), "options.pcm.channels"},
      {PcmOptions(48000, 2, v1::PCM_ENCODING_UNSPECIFIED), "options.pcm.encoding"},
      {no_format, "options.pcm is required"},
  };
  for (const Case& c : cases) {
    std::vector<v1::GenerateResponse> responses;
    const grpc::Status status =
        RunGenerate(server->stub(), {OptionsMessage(c.options)}, &responses);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.mentions;
    EXPECT_NE(status.error_message().find(c.mentions), std::string::npos) << status.error_message();
    EXPECT_TRUE(responses.empty()) << "no header for refused options";
  }
  // Feature frames on a PCM stream, and a PCM stream that ends before enough samples.
  const grpc::Status features =
      RunGenerate(server->stub(), {OptionsMessage(PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE)),
                                   FeaturesMessage(MakeMusic(4, 1))});
  EXPECT_EQ(features.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(features.error_message().find("is feature frames, but options.input is INPUT_KIND_PCM"),
            std::string::npos)
      << features.error_message();
  const grpc::Status too_short =
      RunGenerate(server->stub(), {OptionsMessage(PcmOptions(48000, 2, v1::PCM_ENCODING_S16LE)),
                                   AudioMessage(std::string(400, '\0'))});
  EXPECT_EQ(too_short.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
      << too_short.error_message();
  EXPECT_NE(too_short.error_message().find("PCM input"), std::string::npos)
      << too_short.error_message();
}

TEST(FakeModelLiveTest, GetModelInfoGivesTheLiveLimit) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  ASSERT_OK_AND_ASSIGN(const v1::GetModelInfoResponse info, server->client().GetModelInfo());
  EXPECT_EQ(info.limits().max_live_seconds(), 4 * 3600);
  auto other = TestServer::Start(
      *env, [](service::ServerConfig& c) { c.max_live_duration = absl::Minutes(90); });
  ASSERT_NE(other, nullptr);
  ASSERT_OK_AND_ASSIGN(const v1::GetModelInfoResponse other_info, other->client().GetModelInfo());
  EXPECT_EQ(other_info.limits().max_live_seconds(), 5400);
}

// A live stream's music is bounded by max_live_duration too (x 7.5 frames), however fast it comes;
// max_music_frames (here smaller) does not apply to it.
TEST(FakeModelLiveTest, TheLiveMusicLimitIsMaxLiveDuration) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = TestServer::Start(*env, [](service::ServerConfig& c) {
    c.max_live_duration = absl::Seconds(2);  // 15 music frames
    c.max_music_frames = 10;
  });
  ASSERT_NE(server, nullptr);
  const std::vector<int16_t> samples = StereoClicks(16000, 1.7);  // ~13 frames: within 15
  ManualStream within(server->client().channel(), absl::Seconds(30));
  ASSERT_TRUE(within.SendOptions(PcmOptions(16000, 2, v1::PCM_ENCODING_S16LE)));
  ASSERT_TRUE(SendPcm(within, S16Bytes(samples), 0, 0, 4096, 1));
  within.CloseInput();
  const grpc::Status ok = within.Finish();
  EXPECT_TRUE(ok.ok()) << ok.error_code() << ": " << ok.error_message();
  EXPECT_GT(within.result().summary.music_frames(), 10);

  ManualStream beyond(server->client().channel(), absl::Seconds(30));
  ASSERT_TRUE(beyond.SendOptions(PcmOptions(16000, 2, v1::PCM_ENCODING_S16LE)));
  SendPcm(beyond, S16Bytes(StereoClicks(16000, 4.0)), 0, 0, 4096, 2);
  beyond.CloseInput();
  const grpc::Status status = beyond.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  EXPECT_NE(status.error_message().find("max_live_duration"), std::string::npos)
      << status.error_message();
}

// A one-slot server with no queue: a live stream's end (a limit, a cancellation) must free the
// slot at once, or the next stream is refused.
class LiveLimitTest : public ::testing::Test {
 protected:
  std::unique_ptr<TestServer> Start(const std::function<void(service::ServerConfig&)>& tweak) {
    env_ = MakeFakeEnv();
    return TestServer::Start(*env_, [&](service::ServerConfig& c) {
      c.max_active_streams = 1;
      c.max_queued_streams = 0;
      tweak(c);
    });
  }
  static int64_t Timeouts(TestServer& server, const std::string& limit) {
    return static_cast<int64_t>(Metrics(server).timeouts.Snapshot()[limit]);
  }
  void ExpectTheNextStreamRuns(TestServer& server, std::chrono::milliseconds within) {
    ASSERT_TRUE(
        WaitUntil([&] { return server.server().context().admission().active() == 0; }, within))
        << "the slot was not freed";
    const std::vector<float> music = MakeMusic(20, 77);
    auto stream = server.client().StartGenerate({}, client::MusicInput::Features(music));
    ASSERT_OK_AND_ASSIGN(const client::GenerationResult result, server.client().Collect(*stream));
    EXPECT_EQ(result.codes_up, Offline(*env_, music).codes.up);
    EXPECT_EQ(Metrics(server).live_streams.load(), 0);
  }
  std::shared_ptr<ServiceTestEnv> env_;
};

TEST_F(LiveLimitTest, SilentPcmEndsAfterIdleTimeout) {
  auto server = Start([](service::ServerConfig& c) { c.idle_timeout = absl::Milliseconds(400); });
  ASSERT_NE(server, nullptr);
  ManualStream silent(server->client().channel());
  ASSERT_TRUE(silent.SendOptions(PcmOptions(16000, 1, v1::PCM_ENCODING_S16LE)));
  // Half a second of music at real time, then nothing (and no half-close).
  ASSERT_TRUE(SendPcm(silent, S16Bytes(std::vector<int16_t>(8000, 1000)), 32000, 1, 640, 5));
  const auto stopped = std::chrono::steady_clock::now();
  const grpc::Status status = silent.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_NE(status.error_message().find("(idle_timeout)"), std::string::npos)
      << status.error_message();
  EXPECT_GE(std::chrono::steady_clock::now() - stopped, 350ms) << "ended before the idle timeout";
  EXPECT_EQ(Timeouts(*server, "idle"), 1);
  ExpectTheNextStreamRuns(*server, 5000ms);
}

// Sending at half real time (never idle, never past the music limit), a live stream ends at
// max_live_duration, not at the shorter max_stream_duration of other streams.
TEST_F(LiveLimitTest, ALiveStreamEndsAfterMaxLiveDurationInsteadOfMaxStreamDuration) {
  auto server = Start([](service::ServerConfig& c) {
    c.max_stream_duration = absl::Milliseconds(500);
    c.max_live_duration = absl::Milliseconds(1500);
  });
  ASSERT_NE(server, nullptr);
  ManualStream live(server->client().channel());
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(live.SendOptions(PcmOptions(16000, 1, v1::PCM_ENCODING_S16LE)));
  // 5 s of music at half speed would take 10 s; the call must end long before.
  SendPcm(live, S16Bytes(std::vector<int16_t>(80000, 500)), 32000, 0.5, 640, 6);
  const grpc::Status status = live.Finish();
  const auto lasted = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_NE(status.error_message().find("(max_live_duration)"), std::string::npos)
      << status.error_message();
  EXPECT_GE(lasted, 1400ms);
  EXPECT_LT(lasted, 5000ms);
  EXPECT_EQ(Timeouts(*server, "live_duration"), 1);
  EXPECT_EQ(Timeouts(*server, "duration"), 0);
  ExpectTheNextStreamRuns(*server, 5000ms);
}

TEST_F(LiveLimitTest, CancellingALiveStreamFreesItsSlotAtOnce) {
  auto server = Start([](service::ServerConfig&) {});
  ASSERT_NE(server, nullptr);
  ManualStream live(server->client().channel());
  ASSERT_TRUE(live.SendOptions(PcmOptions(16000, 1, v1::PCM_ENCODING_S16LE)));
  ASSERT_TRUE(SendPcm(live, S16Bytes(StereoClicks(16000, 1.0)), 0, 0, 2000, 8));  // 2 s mono
  ASSERT_TRUE(live.WaitForMotion(1, 10s));
  ASSERT_EQ(server->server().context().admission().active(), 1);
  // The second stream is refused while the live one holds the slot (so the check below can fail);
  // after the cancel the slot must be free within 2 s (the idle limit would take 30 s).
  auto refused = server->client().StartGenerate({}, client::MusicInput::Features(MakeMusic(4, 1)));
  EXPECT_EQ(server->client().Collect(*refused).status().code(),
            absl::StatusCode::kResourceExhausted);
  live.Cancel();
  EXPECT_EQ(live.Finish().error_code(), grpc::StatusCode::CANCELLED);
  ExpectTheNextStreamRuns(*server, 2000ms);
  EXPECT_EQ(Metrics(*server).cancellations.value(), 1);
}

// PCM is counted in the input budget while the front end reads a chunk, then released: 3 MiB of
// samples pass through a 1 MiB budget (it would be full after 1 MiB if chunks stayed counted),
// and what the stream holds stays small.
TEST(FakeModelLiveTest, PcmDoesNotStayInTheInputBudget) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server =
      TestServer::Start(*env, [](service::ServerConfig& c) { c.max_buffered_bytes = 1 << 20; });
  ASSERT_NE(server, nullptr);
  service::MemoryBudget& budget = server->server().context().input_budget();
  ManualStream stream(server->client().channel(), absl::Seconds(120));
  ASSERT_TRUE(stream.SendOptions(PcmOptions(8000, 1, v1::PCM_ENCODING_S16LE)));
  std::vector<int16_t> samples(64 << 10);  // 128 KiB: 8.2 s at 8 kHz
  for (size_t i = 0; i < samples.size(); ++i) {
    samples[i] = static_cast<int16_t>(6000 * std::sin(2 * M_PI * 440 * i / 8000.0));
  }
  const std::string chunk = S16Bytes(samples);
  int64_t most_held = 0;
  for (int i = 0; i < 24; ++i) {  // 3 MiB, 197 s of music
    ASSERT_TRUE(stream.Send(AudioMessage(chunk.substr(0, chunk.size() - (i % 2)))))
        << "the server ended the stream at chunk " << i;
    most_held = std::max(most_held, budget.used());
  }
  stream.CloseInput();
  const grpc::Status status = stream.Finish();
  ASSERT_TRUE(status.ok()) << status.error_code() << ": " << status.error_message();
  // A chunk in flight (128 KiB) plus frames not yet taken by a worker (13 KiB per second of
  // music).
  EXPECT_LT(most_held, 512 << 10);
  ASSERT_TRUE(WaitUntil([&] { return budget.used() == 0; }));
}

}  // namespace
}  // namespace bailando::testing
