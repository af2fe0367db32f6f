// bailando-client (RunClientCli) and the DanceClient library against an in-process server with
// the facade TEST DOUBLE: outputs, exit codes by failure kind, health probe, iterator use.
#include "client/client_cli.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <sstream>
#include <thread>

#include "client/dance_client.h"
#include "client/exit_codes.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando::client {
namespace {

using bailando::testing::FeatureOptions;
using bailando::testing::MakeFakeEnv;
using bailando::testing::MakeMusic;
using bailando::testing::ManualStream;
using bailando::testing::PathExists;
using bailando::testing::ServiceTestEnv;
using bailando::testing::TestServer;

class ClientCliTest : public ::testing::Test {
 protected:
  void SetUp() override { env_ = MakeFakeEnv(); }
  std::string Path(const std::string& name) const { return temp_.File(name); }
  int Run(const std::vector<std::string>& args) {
    out_.str("");
    err_.str("");
    return RunClientCli(args, out_, err_, /*err_is_tty=*/false);
  }
  std::string WriteFeatures(const std::string& name, const std::vector<float>& music) {
    const std::string path = Path(name);
    EXPECT_TRUE(WriteNpy(path, MakeNpy(absl::MakeConstSpan(music),
                                       {static_cast<int64_t>(music.size() / 438), 438}))
                    .ok());
    return path;
  }
  static bool Exists(const std::string& path) { return PathExists(path); }

  std::shared_ptr<ServiceTestEnv> env_;
  bailando::testing::TempDir temp_{"client-cli"};
  std::ostringstream out_, err_;
};

TEST_F(ClientCliTest, FeaturesToJointsAndCodes) {
  auto server = TestServer::Start(*env_);
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(30, 1);
  const std::string features = WriteFeatures("music.npy", music);
  ASSERT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("joints.npy"),
                 "--codes-out", Path("codes.npy")}),
            kExitOk)
      << err_.str();
  const bailando::testing::OfflineResult offline = bailando::testing::Offline(*env_, music);
  absl::StatusOr<NpyArray> joints = ReadNpy(Path("joints.npy"));
  ASSERT_TRUE(joints.ok()) << joints.status();
  EXPECT_EQ(joints->shape, (std::vector<int64_t>{240, 24, 3}));
  EXPECT_EQ(joints->ToFloat(), offline.joints);
  absl::StatusOr<NpyArray> codes = ReadNpy(Path("codes.npy"));
  ASSERT_TRUE(codes.ok()) << codes.status();
  ASSERT_EQ(codes->shape, (std::vector<int64_t>{30, 2}));
  const std::vector<int64_t> values = *codes->ToInt64();
  for (int i = 0; i < 30; ++i) {
    EXPECT_EQ(values[2 * i], offline.codes.up[i]);
    EXPECT_EQ(values[2 * i + 1], offline.codes.down[i]);
  }
  EXPECT_NE(out_.str().find("240 frames (4.00 s at 60 fps) from 30 codes"), std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("timings:"), std::string::npos);
}

// Several --out by extension: joints .npy (twice), a BVH and a glTF of the streamed rotations;
// an unknown extension is refused before anything is sent.
TEST_F(ClientCliTest, OutputsChosenByExtension) {
  auto server = TestServer::Start(*env_);
  ASSERT_NE(server, nullptr);
  const std::string features = WriteFeatures("music.npy", MakeMusic(20, 2));
  ASSERT_EQ(
      Run({"--server", server->address(), "--features", features, "--out", Path("a.npy"), "--out",
           Path("b.npy"), "--out", Path("d.bvh"), "--out", Path("d.glb"), "--quiet"}),
      kExitOk)
      << err_.str();
  ASSERT_OK_AND_ASSIGN(const NpyArray a, ReadNpy(Path("a.npy")));
  ASSERT_OK_AND_ASSIGN(const NpyArray b, ReadNpy(Path("b.npy")));
  EXPECT_EQ(a.data, b.data);
  ASSERT_OK_AND_ASSIGN(const std::string bvh, ReadFile(Path("d.bvh")));
  EXPECT_NE(bvh.find("Frames: 160\n"), std::string::npos);
  ASSERT_OK_AND_ASSIGN(const std::string glb, ReadFile(Path("d.glb")));
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("d.fbx")}),
            kExitBadArguments);
  EXPECT_NE(err_.str().find("unknown dance file type"), std::string::npos) << err_.str();
  EXPECT_FALSE(Exists(Path("d.fbx")));
}

// --cleanup asks the server for cleaned joints (here rigid: not the raw joints, which are not a
// rigid body) and --foot-contacts-out writes the streamed contacts, (frames, 4) uint8 0 / 1; an
// unknown cleanup is a bad argument.
TEST_F(ClientCliTest, CleanupAndFootContacts) {
  auto server = TestServer::Start(*env_);
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(20, 4);
  const std::string features = WriteFeatures("music.npy", music);
  ASSERT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("j.npy"),
                 "--cleanup", "rigid", "--foot-contacts-out", Path("contacts.npy"), "--quiet"}),
            kExitOk)
      << err_.str();
  ASSERT_OK_AND_ASSIGN(const NpyArray joints, ReadNpy(Path("j.npy")));
  EXPECT_NE(joints.ToFloat(), bailando::testing::Offline(*env_, music).joints);
  ASSERT_OK_AND_ASSIGN(const NpyArray contacts, ReadNpy(Path("contacts.npy")));
  EXPECT_EQ(contacts.dtype, NpyDtype::kUInt8);
  EXPECT_EQ(contacts.shape, (std::vector<int64_t>{160, 4}));
  for (uint8_t c : contacts.data) EXPECT_LE(c, 1);
  EXPECT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("k.npy"),
                 "--cleanup", "tidy"}),
            kExitBadArguments);
  EXPECT_FALSE(Exists(Path("k.npy")));
}

TEST_F(ClientCliTest, AudioStreamedAndWholeFile) {
  auto server = TestServer::Start(*env_);
  ASSERT_NE(server, nullptr);
  const std::string audio = Path("song.wav");
  ASSERT_TRUE(WriteFileAtomically(audio, env_->audio).ok());
  for (bool whole : {false, true}) {
    std::vector<std::string> args = {"--server", server->address(), "--audio", audio,
                                     "--out",    Path("a.npy"),     "--quiet"};
    if (whole) args.push_back("--whole-file");
    ASSERT_EQ(Run(args), kExitOk) << err_.str();
    EXPECT_TRUE(out_.str().empty());  // --quiet
    absl::StatusOr<NpyArray> joints = ReadNpy(Path("a.npy"));
    ASSERT_TRUE(joints.ok());
    EXPECT_EQ(joints->shape[0], 8 * (1 + static_cast<int64_t>(env_->audio.size()) / 64));
  }
}

TEST_F(ClientCliTest, BadArgumentsAndBadLocalInputExitWith2) {
  EXPECT_EQ(Run({}), kExitBadArguments);
  EXPECT_EQ(Run({"--bogus"}), kExitBadArguments);
  EXPECT_EQ(Run({"--features"}), kExitBadArguments);
  EXPECT_EQ(Run({"--audio", "a.wav", "--features", "b.npy", "--out", "x.npy"}), kExitBadArguments);
  EXPECT_EQ(Run({"--features", Path("missing.npy"), "--out", Path("x.npy")}), kExitBadArguments);
  const std::string narrow = Path("narrow.npy");
  ASSERT_TRUE(
      WriteNpy(narrow, MakeNpy(absl::MakeConstSpan(std::vector<float>(20, 0.f)), {2, 10})).ok());
  EXPECT_EQ(Run({"--features", narrow, "--out", Path("x.npy")}), kExitBadArguments);
  EXPECT_NE(err_.str().find("expected (N, 438)"), std::string::npos) << err_.str();
  EXPECT_EQ(Run({"--features", narrow, "--out", Path("x.npy"), "--start-codes", "1"}),
            kExitBadArguments);
  EXPECT_EQ(Run({"--features", narrow, "--out", Path("x.npy"), "--deadline", "-1"}),
            kExitBadArguments);
  EXPECT_EQ(Run({"--help"}), kExitOk);
  EXPECT_NE(out_.str().find("Exit codes"), std::string::npos) << out_.str();
}

TEST_F(ClientCliTest, ServerRejectionExitsWith3AndLeavesNoOutput) {
  auto server = TestServer::Start(*env_);
  ASSERT_NE(server, nullptr);
  const std::string features = WriteFeatures("music.npy", MakeMusic(10, 2));
  EXPECT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("j.npy"),
                 "--shift", "99"}),
            kExitRejected);
  EXPECT_NE(err_.str().find("INVALID_ARGUMENT: options.shift = 99"), std::string::npos)
      << err_.str();
  EXPECT_FALSE(Exists(Path("j.npy")));
  EXPECT_FALSE(Exists(Path("j.npy.partial")));
}

// Every final status has its exit code: "retry later" (UNAVAILABLE: unreachable, loading,
// draining) is 4; FAILED_PRECONDITION is a rejection, not "retry".
TEST(RemoteExitCodeTest, EachStatusHasItsExitCode) {
  EXPECT_EQ(RemoteExitCode(absl::OkStatus()), kExitOk);
  EXPECT_EQ(RemoteExitCode(absl::InvalidArgumentError("")), kExitRejected);
  EXPECT_EQ(RemoteExitCode(absl::OutOfRangeError("")), kExitRejected);
  EXPECT_EQ(RemoteExitCode(absl::FailedPreconditionError("")), kExitRejected);
  EXPECT_EQ(RemoteExitCode(absl::UnavailableError("the model is still loading")), kExitUnavailable);
  EXPECT_EQ(RemoteExitCode(absl::ResourceExhaustedError("")), kExitOverloaded);
  EXPECT_EQ(RemoteExitCode(absl::DeadlineExceededError("")), kExitDeadline);
  EXPECT_EQ(RemoteExitCode(absl::CancelledError("")), kExitCancelled);
  EXPECT_EQ(RemoteExitCode(absl::InternalError("")), kExitFailure);
  EXPECT_EQ(RemoteExitCode(absl::UnknownError("")), kExitFailure);
}

TEST_F(ClientCliTest, UnreachableServerExitsWith4) {
  int port = 0;
  {
    auto server = TestServer::Start(*env_);  // a port that was just free, now closed again
    ASSERT_NE(server, nullptr);
    port = server->server().port();
  }
  const std::string address = "127.0.0.1:" + std::to_string(port);
  const std::string features = WriteFeatures("music.npy", MakeMusic(10, 3));
  EXPECT_EQ(
      Run({"--server", address, "--features", features, "--out", Path("j.npy"), "--deadline", "5"}),
      kExitUnavailable)
      << err_.str();
  EXPECT_EQ(Run({"--server", address, "--health"}), kExitUnavailable);
}

TEST_F(ClientCliTest, OverloadExitsWith5) {
  auto server = TestServer::Start(*env_, [](service::ServerConfig& c) {
    c.max_active_streams = 1;
    c.max_queued_streams = 0;
  });
  ASSERT_NE(server, nullptr);
  ManualStream holder(server->client().channel());
  ASSERT_TRUE(holder.SendOptions(FeatureOptions()));
  ASSERT_TRUE(bailando::testing::WaitUntil(
      [&] { return server->server().context().admission().active() == 1; }));
  const std::string features = WriteFeatures("music.npy", MakeMusic(10, 4));
  EXPECT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("j.npy")}),
            kExitOverloaded)
      << err_.str();
}

TEST_F(ClientCliTest, DeadlineExitsWith6) {
  auto server = TestServer::Start(*env_);
  ASSERT_NE(server, nullptr);
  // 40 frames paced at 7.5 fps take 5.3 s; the deadline is 0.5 s.
  const std::string features = WriteFeatures("music.npy", MakeMusic(40, 5));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(Run({"--server", server->address(), "--features", features, "--out", Path("j.npy"),
                 "--pace", "--deadline", "0.5"}),
            kExitDeadline)
      << err_.str();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(4));
  EXPECT_FALSE(Exists(Path("j.npy")));
}

TEST_F(ClientCliTest, HealthProbeExits0OnlyWhenServing) {
  auto gate = std::make_shared<bailando::testing::LoadGate>();
  service::ModelBackend backend = env_->backend;
  backend.load_model = [inner = env_->backend.load_model, gate](const std::string& dir,
                                                                const LoadOptions& o) {
    gate->Wait();
    return inner(dir, o);
  };
  auto server = TestServer::Start(*env_, {}, &backend, /*wait_for_model=*/false);
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(Run({"--server", server->address(), "--health"}), kExitFailure);
  EXPECT_EQ(out_.str(), "NOT_SERVING\n");
  EXPECT_EQ(Run({"--server", server->address(), "--info"}), kExitUnavailable);  // still loading
  gate->Open();
  ASSERT_TRUE(server->server().WaitForModel(absl::Seconds(30)).ok());
  EXPECT_EQ(Run({"--server", server->address(), "--health"}), kExitOk);
  EXPECT_EQ(out_.str(), "SERVING\n");
  EXPECT_EQ(Run({"--server", server->address(), "--health", "--health-service",
                 "bailando.v1.DanceService"}),
            kExitOk);
  EXPECT_EQ(Run({"--server", server->address(), "--info"}), kExitOk);
  EXPECT_NE(out_.str().find("model fake-test-double"), std::string::npos) << out_.str();
}

TEST(DanceClientTest, ReadIteratesTheStreamAndCancelStopsIt) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = TestServer::Start(*env);
  ASSERT_NE(server, nullptr);
  SendOptions paced;
  paced.pace_fps = 15;  // 60 frames: 4 s
  paced.frames_per_message = 2;
  auto stream = server->client().StartGenerate({}, MusicInput::Features(MakeMusic(60, 6)), paced);
  v1::GenerateResponse response;
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_TRUE(response.has_header());
  EXPECT_EQ(response.header().expected_frames(), 480);
  ASSERT_TRUE(stream->Read(&response));  // frames arrive while the input is still being sent
  EXPECT_TRUE(response.has_motion());
  const auto start = std::chrono::steady_clock::now();
  stream->Cancel();
  while (stream->Read(&response)) {
  }
  EXPECT_EQ(stream->Finish().code(), absl::StatusCode::kCancelled);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
  EXPECT_TRUE(bailando::testing::WaitUntil(
      [&] { return server->server().context().admission().active() == 0; }));
}

}  // namespace
}  // namespace bailando::client
