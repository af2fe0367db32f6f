// Live (PCM) input in the client: the latency computation on a synthetic timeline, the PCM reader,
// the sender's chunks and pace against a recording DanceService (any server may split or keep
// bytes; this one checks what arrived), the --live / --pcm flags, and bailando-client --live
// against the real server on the tiny reference model.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/client_cli.h"
#include "client/dance_client.h"
#include "client/exit_codes.h"
#include "client/live_latency.h"
#include "client/pcm_source.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando::client {
namespace {

using std::chrono::milliseconds;
using TimePoint = LatencyClock::time_point;

// ---- the latency computation -----------------------------------------------------------------

TEST(LiveLatencyTest, SampleOfADanceFrameIsItsMusicTime) {
  EXPECT_EQ(SampleOfDanceFrame(0, 48000), 0);
  EXPECT_EQ(SampleOfDanceFrame(1, 48000), 800);
  EXPECT_EQ(SampleOfDanceFrame(60, 44100), 44100);
  EXPECT_EQ(SampleOfDanceFrame(1, 44100), 735);
  EXPECT_EQ(SampleOfDanceFrame(1, 22050), 367);  // floor(367.5)
  EXPECT_EQ(SampleOfDanceFrame(3600 * 60, 48000), int64_t{3600} * 48000);
}

// 48 kHz, 20 ms chunks (960 samples): chunk k (samples [960k, 960k + 960)) is sent at
// t0 + 20 (k + 1) ms. Dance frame f is sample 800 f.
TEST(LiveLatencyTest, FrameLatencyIsArrivalMinusTheSendingOfItsSample) {
  const TimePoint t0 = LatencyClock::now();
  const auto at = [&](double ms) {
    return t0 + std::chrono::duration_cast<LatencyClock::duration>(
                    std::chrono::duration<double, std::milli>(ms));
  };
  PcmSendLog log(48000);
  for (int k = 0; k < 10; ++k) log.RecordSent(960 * (k + 1), at(20.0 * (k + 1)));
  log.RecordSent(960 * 10, at(500));  // adds no sample: ignored
  EXPECT_EQ(log.samples_sent(), 9600);
  std::vector<double> latencies;
  // Frames 0..7 arrive at 300 ms: frame f's sample 800 f is in chunk floor(800 f / 960).
  log.AppendFrameLatencies(0, 8, at(300), &latencies);
  ASSERT_EQ(latencies.size(), 8u);
  for (int f = 0; f < 8; ++f) {
    const int chunk = 800 * f / 960;
    EXPECT_NEAR(latencies[f], 0.300 - 0.020 * (chunk + 1), 1e-9) << "frame " << f;
  }
  EXPECT_NEAR(latencies[0], 0.280, 1e-9);
  EXPECT_NEAR(latencies[7], 0.180, 1e-9);  // sample 5600: chunk 5, sent at 120 ms
  // The sends before the last frame's chunk (5) are forgotten: chunks 5..9 are kept.
  EXPECT_EQ(log.retained_sends(), 5u);
  // Frame 11 (sample 8800, chunk 9, sent at 200 ms) arriving at 150 ms would be ahead of its
  // music: clamped to 0 and counted. So are frames past the samples sent while the input runs.
  latencies.clear();
  log.AppendFrameLatencies(11, 1, at(150), &latencies);
  log.AppendFrameLatencies(12, 2, at(400), &latencies);  // samples 9600, 10400: not sent
  EXPECT_EQ(latencies, (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(log.frames_ahead_of_music(), 3);
  // Once the input has ended, frames after the last sample count from the last send (200 ms).
  log.MarkEnded();
  latencies.clear();
  log.AppendFrameLatencies(14, 2, at(450), &latencies);
  ASSERT_EQ(latencies.size(), 2u);
  EXPECT_NEAR(latencies[0], 0.250, 1e-9);
  EXPECT_NEAR(latencies[1], 0.250, 1e-9);
  EXPECT_EQ(log.frames_ahead_of_music(), 3);
}

TEST(LiveLatencyTest, PercentilesInterpolateBetweenOrderStatistics) {
  std::vector<double> values;
  for (int i = 100; i >= 1; --i) values.push_back(i);  // unsorted on purpose
  const LatencyPercentiles p = SummarizeLatencies(values);
  EXPECT_EQ(p.count, 100);
  EXPECT_DOUBLE_EQ(p.p50, 50.5);
  EXPECT_DOUBLE_EQ(p.p95, 95.05);
  EXPECT_DOUBLE_EQ(p.p99, 99.01);
  EXPECT_DOUBLE_EQ(p.max, 100);
  EXPECT_DOUBLE_EQ(Percentile({3, 1, 2}, 0.5), 2);
  EXPECT_DOUBLE_EQ(Percentile({}, 0.5), 0);
  EXPECT_EQ(SummarizeLatencies({}).count, 0);
}

// ---- the PCM reader --------------------------------------------------------------------------

std::string TestBytes(size_t n, uint32_t seed) {
  std::string bytes(n, '\0');
  uint32_t state = seed;
  for (char& c : bytes) {
    state = state * 1664525u + 1013904223u;
    c = static_cast<char>(state >> 24);
  }
  return bytes;
}

// Writes `bytes` into `fd` in pieces of irregular sizes with pauses, then closes it.
std::thread WriteInPieces(int fd, std::string bytes, milliseconds pause) {
  return std::thread([fd, bytes = std::move(bytes), pause] {
    size_t at = 0, piece = 1;
    while (at < bytes.size()) {
      const size_t n = std::min(piece, bytes.size() - at);
      EXPECT_EQ(write(fd, bytes.data() + at, n), static_cast<ssize_t>(n));
      at += n;
      piece = piece * 7 % 1013 + 1;
      if (pause.count() > 0) std::this_thread::sleep_for(pause);
    }
    close(fd);
  });
}

TEST(PcmSourceTest, APipeIsReadAsItArrivesInPiecesOfAtMostTheCapacity) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const std::string bytes = TestBytes(20000, 1);
  std::unique_ptr<PcmByteSource> source = PcmSourceFromFd(fds[0]);
  std::thread writer = WriteInPieces(fds[1], bytes, milliseconds(1));
  std::string received;
  char buffer[333];
  bool end = false;
  int reads = 0;
  while (!end) {
    ASSERT_OK_AND_ASSIGN(const size_t n,
                         source->Read(buffer, sizeof(buffer), absl::Milliseconds(200), &end));
    ASSERT_LE(n, sizeof(buffer));
    if (n > 0) ++reads;
    received.append(buffer, n);
  }
  writer.join();
  close(fds[0]);
  EXPECT_EQ(received, bytes);
  EXPECT_GT(reads, 20000 / 333);
}

TEST(PcmSourceTest, NothingYetIsNotTheEnd) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  std::unique_ptr<PcmByteSource> source = PcmSourceFromFd(fds[0]);
  char buffer[16];
  bool end = true;
  ASSERT_OK_AND_ASSIGN(size_t n,
                       source->Read(buffer, sizeof(buffer), absl::Milliseconds(20), &end));
  EXPECT_EQ(n, 0u);
  EXPECT_FALSE(end);
  ASSERT_EQ(write(fds[1], "abc", 3), 3);
  ASSERT_OK_AND_ASSIGN(n, source->Read(buffer, sizeof(buffer), absl::Milliseconds(20), &end));
  EXPECT_EQ(std::string(buffer, n), "abc");
  EXPECT_FALSE(end);
  close(fds[1]);
  ASSERT_OK_AND_ASSIGN(n, source->Read(buffer, sizeof(buffer), absl::Milliseconds(20), &end));
  EXPECT_EQ(n, 0u);
  EXPECT_TRUE(end);
  close(fds[0]);
  EXPECT_EQ(OpenPcmSource("/nonexistent/pcm.raw").status().code(), absl::StatusCode::kNotFound);
}

// ---- a recording DanceService ----------------------------------------------------------------

// Records the PCM stream it gets and answers like a causal live server: the header at once, then
// each 8-frame motion chunk as soon as the samples of its frames have arrived (or, with `ahead`,
// 80 frames at the first chunk, before their music), the rest at the half-close, a summary.
class RecordingService final : public v1::DanceService::Service {
 public:
  explicit RecordingService(bool ahead = false) : ahead_(ahead) {}

  grpc::Status Generate(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::GenerateResponse, v1::GenerateRequest>* stream) override {
    v1::GenerateRequest request;
    if (!stream->Read(&request) || !request.has_options()) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "options first");
    }
    const v1::GenerateOptions options = request.options();
    const int bytes_per_frame = PcmBytesPerFrame(options.pcm());
    if (options.input() != v1::INPUT_KIND_PCM || bytes_per_frame == 0) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "not a PCM stream");
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      options_ = options;
      chunks_.clear();  // one call's
    }
    v1::GenerateResponse response;
    response.mutable_header()->set_fps(60);
    response.mutable_header()->set_live(true);
    response.mutable_header()->set_feature_delay_seconds(0.25);
    stream->Write(response);
    int64_t next_frame = 0, bytes = 0;
    const auto send_chunk = [&] {
      response.Clear();
      v1::MotionChunk* motion = response.mutable_motion();
      motion->set_first_frame(next_frame);
      motion->set_num_frames(8);
      motion->mutable_joints()->Resize(8 * 24 * 3, 0.f);
      for (int i = 0; i < 1; ++i) {
        motion->add_codes_up(next_frame / 8);
        motion->add_codes_down(next_frame / 8);
      }
      next_frame += 8;
      return stream->Write(response);
    };
    while (stream->Read(&request)) {
      const std::string& data = request.audio().data();
      bytes += static_cast<int64_t>(data.size());
      {
        std::lock_guard<std::mutex> lock(mu_);
        chunks_.push_back(data);
      }
      const int64_t samples = bytes / bytes_per_frame;
      if (ahead_ && next_frame == 0) {
        while (next_frame < 80) send_chunk();
      }
      while (SampleOfDanceFrame(next_frame + 7, options.pcm().sample_rate_hz()) < samples) {
        if (!send_chunk()) return grpc::Status::CANCELLED;
      }
    }
    if (context->IsCancelled()) return grpc::Status::CANCELLED;
    // The end: the frames up to the last sample's music frame (7.5 fps), as a flush.
    const int64_t samples = bytes / bytes_per_frame;
    const int64_t music_frames =
        1 + samples * 15 / (2 * static_cast<int64_t>(options.pcm().sample_rate_hz()));
    while (next_frame < 8 * music_frames) send_chunk();
    response.Clear();
    response.mutable_summary()->set_frames(next_frame);
    stream->Write(response);
    return grpc::Status::OK;
  }

  v1::GenerateOptions options() {
    std::lock_guard<std::mutex> lock(mu_);
    return options_;
  }
  std::vector<std::string> chunks() {
    std::lock_guard<std::mutex> lock(mu_);
    return chunks_;
  }
  std::string received() {
    std::string all;
    for (const std::string& c : chunks()) all += c;
    return all;
  }

 private:
  const bool ahead_;
  std::mutex mu_;
  v1::GenerateOptions options_;
  std::vector<std::string> chunks_;
};

class RecordingServer {
 public:
  explicit RecordingServer(bool ahead = false) : service_(ahead) {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
  }
  ~RecordingServer() { server_->Shutdown(std::chrono::system_clock::now()); }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }
  RecordingService& service() { return service_; }

 private:
  RecordingService service_;
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

std::string F32Le(const std::vector<float>& samples) {
  std::string bytes(samples.size() * 4, '\0');
  for (size_t i = 0; i < samples.size(); ++i) {
    uint32_t bits = 0;
    std::memcpy(&bits, &samples[i], 4);
    for (int b = 0; b < 4; ++b) bytes[4 * i + b] = static_cast<char>((bits >> (8 * b)) & 0xff);
  }
  return bytes;
}

std::vector<float> Tone(int samples, int rate) {
  std::vector<float> tone(static_cast<size_t>(samples));
  for (int i = 0; i < samples; ++i) tone[i] = 0.5f * std::sin(2 * M_PI * 440.0 * i / rate);
  return tone;
}

TEST(LiveSendTest, SamplesGoOutAsF32LeInChunksOf20MsAtThePace) {
  RecordingServer server;
  std::unique_ptr<DanceClient> client = DanceClient::Connect(server.address());
  const int rate = 16000;
  const std::vector<float> music = Tone(rate * 2, rate);  // 2 s
  SendOptions send;
  send.pcm_pace = 4;  // 0.5 s
  const auto start = std::chrono::steady_clock::now();
  auto stream = client->StartGenerate({}, MusicInput::PcmSamples(music, rate), send);
  ASSERT_OK_AND_ASSIGN(const GenerationResult result, client->Collect(*stream));
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(wall, 0.5);
  EXPECT_LT(wall, 2.0);  // not real time
  const v1::GenerateOptions options = server.service().options();
  EXPECT_EQ(options.input(), v1::INPUT_KIND_PCM);
  EXPECT_EQ(options.pcm().sample_rate_hz(), rate);
  EXPECT_EQ(options.pcm().channels(), 1);
  EXPECT_EQ(options.pcm().encoding(), v1::PCM_ENCODING_F32LE);
  EXPECT_EQ(server.service().received(), F32Le(music));
  const std::vector<std::string> chunks = server.service().chunks();
  ASSERT_EQ(chunks.size(), 100u);  // 2 s in 20 ms chunks
  for (const std::string& c : chunks) EXPECT_EQ(c.size(), 320u * 4);
  // Every frame has a latency; none arrived before its music; at 4x real time a chunk of 8
  // frames (133 ms of music) is complete 33 ms after its first sample was sent.
  ASSERT_EQ(result.frame_latency_seconds.size(), static_cast<size_t>(result.frames()));
  EXPECT_EQ(result.frames(), 8 * (1 + 2 * 15 / 2));
  EXPECT_EQ(stream->pcm_send_log()->frames_ahead_of_music(), 0);
  for (double latency : result.frame_latency_seconds) EXPECT_GE(latency, 0);
  EXPECT_LT(SummarizeLatencies(result.frame_latency_seconds).p50, 0.5);
  EXPECT_TRUE(result.header.live());
}

TEST(LiveSendTest, AsFastAsPossibleWithPaceZero) {
  RecordingServer server;
  std::unique_ptr<DanceClient> client = DanceClient::Connect(server.address());
  SendOptions send;
  send.pcm_pace = 0;
  const auto start = std::chrono::steady_clock::now();
  auto stream = client->StartGenerate({}, MusicInput::PcmSamples(Tone(48000 * 20, 48000), 48000),
                                      send);  // 20 s of music
  ASSERT_OK_AND_ASSIGN(const GenerationResult result, client->Collect(*stream));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
  EXPECT_EQ(server.service().chunks().size(), 1000u);
  EXPECT_EQ(result.frames(), 8 * 151);
}

TEST(LiveSendTest, AServerAheadOfTheMusicIsCounted) {
  RecordingServer server(/*ahead=*/true);
  std::unique_ptr<DanceClient> client = DanceClient::Connect(server.address());
  SendOptions send;
  send.pcm_pace = 2;
  auto stream =
      client->StartGenerate({}, MusicInput::PcmSamples(Tone(8000, 8000), 8000), send);  // 1 s
  ASSERT_OK_AND_ASSIGN(const GenerationResult result, client->Collect(*stream));
  // 80 frames came with the first 20 ms: all but frame 0 (sample 0) before their music.
  EXPECT_GE(stream->pcm_send_log()->frames_ahead_of_music(), 70);
  EXPECT_EQ(result.frame_latency_seconds.size(), static_cast<size_t>(result.frames()));
}

TEST(LiveSendTest, StopInputHalfClosesAndKeepsTheDance) {
  RecordingServer server;
  std::unique_ptr<DanceClient> client = DanceClient::Connect(server.address());
  std::atomic<bool> stop{false};
  SendOptions send;
  send.stop_input = &stop;  // real time: 60 s of music
  auto stream =
      client->StartGenerate({}, MusicInput::PcmSamples(Tone(8000 * 60, 8000), 8000), send);
  std::thread stopper([&] {
    std::this_thread::sleep_for(milliseconds(600));
    stop = true;
  });
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<GenerationResult> result = client->Collect(*stream);
  stopper.join();
  ASSERT_OK(result.status());
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  const size_t samples = server.service().received().size() / 4;
  EXPECT_GT(samples, 8000u * 4 / 10);
  EXPECT_LT(samples, 8000u * 3);
  EXPECT_GT(result->frames(), 0);
}

// ---- the command line ------------------------------------------------------------------------

class LiveCliTest : public ::testing::Test {
 protected:
  int Run(const std::vector<std::string>& args, const CliIo& io = {}) {
    out_.str("");
    err_.str("");
    return RunClientCli(args, out_, err_, /*err_is_tty=*/false, io);
  }
  std::string Path(const std::string& name) const { return temp_.File(name); }
  // A 16-bit PCM WAV file of `samples` (mono), written by hand (44-byte header).
  std::string WriteWav(const std::string& name, const std::vector<int16_t>& samples, int rate) {
    std::string wav;
    const auto u32 = [&](uint32_t v) {
      for (int b = 0; b < 4; ++b) wav += static_cast<char>((v >> (8 * b)) & 0xff);
    };
    const auto u16 = [&](uint16_t v) {
      wav += static_cast<char>(v & 0xff);
      wav += static_cast<char>(v >> 8);
    };
    const uint32_t data_bytes = static_cast<uint32_t>(2 * samples.size());
    wav += "RIFF";
    u32(36 + data_bytes);
    wav += "WAVEfmt ";
    u32(16);
    u16(1);  // PCM
    u16(1);  // mono
    u32(static_cast<uint32_t>(rate));
    u32(static_cast<uint32_t>(2 * rate));
    u16(2);
    u16(16);
    wav += "data";
    u32(data_bytes);
    for (int16_t s : samples) u16(static_cast<uint16_t>(s));
    const std::string path = Path(name);
    EXPECT_TRUE(WriteFileAtomically(path, wav).ok());
    return path;
  }

  bailando::testing::TempDir temp_{"live-cli"};
  std::ostringstream out_, err_;
};

TEST_F(LiveCliTest, BadLiveAndPcmFlagsExitWith2) {
  const std::string out = Path("j.npy");
  const auto bad = [&](std::vector<std::string> args, const std::string& message) {
    args.insert(args.end(), {"--out", out, "--server", "127.0.0.1:1"});
    EXPECT_EQ(Run(args), kExitBadArguments) << absl::StrJoin(args, " ");
    EXPECT_NE(err_.str().find(message), std::string::npos) << err_.str();
  };
  bad({"--pcm", "-"}, "--pcm needs --pcm-rate");
  bad({"--pcm", "-", "--pcm-rate", "4000"}, "--pcm-rate 4000 is outside [8000, 192000] Hz");
  bad({"--pcm", "-", "--pcm-rate", "192001"}, "--pcm-rate 192001 is outside");
  bad({"--pcm", "-", "--pcm-rate", "48000", "--pcm-channels", "9"},
      "--pcm-channels 9 is outside [1, 8]");
  bad({"--pcm", "-", "--pcm-rate", "48000", "--pcm-channels", "0"}, "--pcm-channels 0");
  bad({"--pcm", "-", "--pcm-rate", "48000", "--pcm-format", "s24le"}, "--pcm-format");
  bad({"--pcm-rate", "48000", "--live", "a.wav"}, "--pcm-rate requires --pcm");
  bad({"--live", "a.wav", "--pcm", "-", "--pcm-rate", "48000"}, "excludes");
  bad({"--live", "a.wav", "--audio", "b.wav"}, "excludes");
  bad({"--live", "a.wav", "--pace", "-1"}, "--pace");
  bad({"--audio", "b.wav", "--pace", "2"}, "--pace applies to --features, --live and --pcm");
  bad({"--live", Path("missing.wav")}, "missing.wav");
  bad({"--pcm", Path("missing.raw"), "--pcm-rate", "48000"}, "missing.raw");
  const std::string empty = Path("empty.wav");
  ASSERT_TRUE(WriteFileAtomically(empty, "").ok());
  bad({"--live", empty}, "empty.wav");
}

// `--pcm -` reads the descriptor it is given (stdin in the binary) until it ends and sends every
// byte, in the split the reads make, with the format of the flags; the dance is written and the
// latency printed.
TEST_F(LiveCliTest, PcmFromStdinIsSentAsItArrives) {
  RecordingServer server;
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const int rate = 8000;
  const std::string bytes = TestBytes(static_cast<size_t>(rate) * 2 * 2 + 3, 7);  // ~1 s s16 x2
  std::thread writer = WriteInPieces(fds[1], bytes, milliseconds(0));
  CliIo io;
  io.stdin_fd = fds[0];
  const int code =
      Run({"--server", server.address(), "--pcm", "-", "--pcm-rate", "8000", "--pcm-channels", "2",
           "--pcm-format", "s16le", "--out", Path("j.npy"), "--codes-out", Path("c.npy")},
          io);
  writer.join();
  close(fds[0]);
  ASSERT_EQ(code, kExitOk) << err_.str();
  EXPECT_EQ(server.service().received(), bytes);
  const v1::GenerateOptions options = server.service().options();
  EXPECT_EQ(options.input(), v1::INPUT_KIND_PCM);
  EXPECT_EQ(options.pcm().sample_rate_hz(), 8000);
  EXPECT_EQ(options.pcm().channels(), 2);
  EXPECT_EQ(options.pcm().encoding(), v1::PCM_ENCODING_S16LE);
  for (const std::string& c : server.service().chunks()) EXPECT_LE(c.size(), 160u * 4);  // 20 ms
  ASSERT_OK_AND_ASSIGN(const NpyArray joints, ReadNpy(Path("j.npy")));
  EXPECT_EQ(joints.shape[0], 8 * (1 + 8000 * 15 / 16000));
  EXPECT_NE(
      out_.str().find("live latency (frame arrival - sending of its music sample, 64 frames)"),
      std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("front-end delay 0.250 s"), std::string::npos) << out_.str();
}

// --live decodes the file and sends its samples as mono f32le at the file's rate, at the pace
// asked for; the first SIGINT (stop_input) ends the input and keeps the dance.
TEST_F(LiveCliTest, LiveFileIsDecodedAndSentAtThePace) {
  RecordingServer server;
  const int rate = 8000;
  std::vector<int16_t> samples(rate * 2);  // 2 s
  for (size_t i = 0; i < samples.size(); ++i)
    samples[i] = static_cast<int16_t>(10000 * std::sin(0.05 * static_cast<double>(i)));
  const std::string wav = WriteWav("song.wav", samples, rate);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(
      Run({"--server", server.address(), "--live", wav, "--pace", "4", "--out", Path("j.npy")}),
      kExitOk)
      << err_.str();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(wall, 0.5);
  EXPECT_LT(wall, 1.9);
  std::vector<float> expected(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) expected[i] = samples[i] / 32768.0f;
  EXPECT_EQ(server.service().received(), F32Le(expected));
  EXPECT_EQ(server.service().options().pcm().encoding(), v1::PCM_ENCODING_F32LE);
  EXPECT_EQ(server.service().options().pcm().sample_rate_hz(), rate);
  EXPECT_NE(out_.str().find("live latency"), std::string::npos) << out_.str();

  // Real time by default: 2 s, ended after 0.5 s by the stop flag.
  std::atomic<bool> stop{false};
  CliIo io;
  io.stop_input = &stop;
  std::thread stopper([&] {
    std::this_thread::sleep_for(milliseconds(500));
    stop = true;
  });
  const auto again = std::chrono::steady_clock::now();
  EXPECT_EQ(Run({"--server", server.address(), "--live", wav, "--out", Path("k.npy")}, io), kExitOk)
      << err_.str();
  stopper.join();
  EXPECT_LT(std::chrono::steady_clock::now() - again, std::chrono::milliseconds(1500));
  EXPECT_LT(server.service().received().size(), expected.size() * 4 / 2);
  EXPECT_TRUE(bailando::testing::PathExists(Path("k.npy")));
}

// ---- against the real server -----------------------------------------------------------------

// bailando-client --live on the tiny reference model, at 8x real time: a live stream's dance
// (6 s of music), one latency per frame, none ahead of its music.
TEST_F(LiveCliTest, LiveFileAgainstTheRealServer) {
  std::shared_ptr<bailando::testing::ServiceTestEnv> env = bailando::testing::MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = bailando::testing::TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const std::string song = bailando::testing::TestDataPath("audio/synth120.flac");  // 6 s
  ASSERT_EQ(Run({"--server", server->address(), "--live", song, "--pace", "8", "--low-latency",
                 "--out", Path("j.npy"), "--codes-out", Path("c.npy")}),
            kExitOk)
      << err_.str();
  ASSERT_OK_AND_ASSIGN(const NpyArray joints, ReadNpy(Path("j.npy")));
  ASSERT_OK_AND_ASSIGN(const NpyArray codes, ReadNpy(Path("c.npy")));
  EXPECT_GT(codes.shape[0], 2);
  EXPECT_EQ(joints.shape[0], 8 * codes.shape[0]);
  const std::string text = out_.str();
  EXPECT_NE(text.find(absl::StrCat("live latency (frame arrival - sending of its music sample, ",
                                   joints.shape[0], " frames)")),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("warning"), std::string::npos) << text;
}

// `--pcm -` on the real server: s16le stereo from a pipe, in odd splits; then non-finite f32
// samples, which the server refuses (exit 3).
TEST_F(LiveCliTest, PcmFromStdinAgainstTheRealServer) {
  std::shared_ptr<bailando::testing::ServiceTestEnv> env = bailando::testing::MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  auto server = bailando::testing::TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  const int rate = 16000;
  std::string pcm;
  for (int i = 0; i < rate * 3; ++i) {  // 3 s: a tone with a click every 0.5 s, both channels
    const double v = 0.3 * std::sin(2 * M_PI * 330.0 * i / rate) + (i % (rate / 2) < 80 ? 0.6 : 0);
    const auto s = static_cast<int16_t>(v * 32767);
    for (int channel = 0; channel < 2; ++channel) {
      pcm += static_cast<char>(s & 0xff);
      pcm += static_cast<char>((s >> 8) & 0xff);
    }
  }
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  std::thread writer = WriteInPieces(fds[1], pcm, milliseconds(0));
  CliIo io;
  io.stdin_fd = fds[0];
  const int code = Run({"--server", server->address(), "--pcm", "-", "--pcm-rate", "16000",
                        "--pcm-channels", "2", "--pcm-format", "s16le", "--low-latency", "--out",
                        Path("j.npy"), "--codes-out", Path("c.npy")},
                       io);
  writer.join();
  close(fds[0]);
  ASSERT_EQ(code, kExitOk) << err_.str();
  ASSERT_OK_AND_ASSIGN(const NpyArray codes, ReadNpy(Path("c.npy")));
  EXPECT_GE(codes.shape[0], 20);  // 3 s at 7.5 fps: about 22 music frames
  EXPECT_NE(out_.str().find("live latency"), std::string::npos) << out_.str();

  const float nan = std::nanf("");
  std::string bad = F32Le(std::vector<float>(8000, 0.1f));  // 32 KB: fits in the pipe
  bad += F32Le({nan});
  ASSERT_EQ(pipe(fds), 0);
  writer = WriteInPieces(fds[1], bad, milliseconds(0));
  io.stdin_fd = fds[0];
  EXPECT_EQ(Run({"--server", server->address(), "--pcm", "-", "--pcm-rate", "16000",
                 "--pcm-channels", "1", "--pcm-format", "f32le", "--out", Path("k.npy")},
                io),
            kExitRejected)
      << err_.str();
  writer.join();
  close(fds[0]);
  EXPECT_NE(err_.str().find("INVALID_ARGUMENT"), std::string::npos) << err_.str();
  EXPECT_FALSE(bailando::testing::PathExists(Path("k.npy")));
}

}  // namespace
}  // namespace bailando::client
