// What an operator's probes and tenants see, in-process on the facade TEST DOUBLE: liveness and
// readiness (HTTP /livez and /readyz on the metrics and gateway ports, gRPC health) while the model
// loads and while the server drains, and the per-token stream limit (--max_streams_per_token).
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <thread>

#include "absl/strings/match.h"
#include "core/common/file_io.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando::testing {
namespace {

using client::MusicInput;

constexpr char kDanceService[] = "bailando.v1.DanceService";

const ServiceTestEnv& FakeEnv() {
  static const std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  return *env;
}

// The three probes of one HTTP port: status and body of /livez, /readyz, /healthz.
struct Probes {
  std::pair<int, std::string> livez, readyz, healthz;
};
Probes ProbesOf(int port) {
  return {HttpGet(port, "/livez"), HttpGet(port, "/readyz"), HttpGet(port, "/healthz")};
}

// Both gRPC health names the probes of deploy/k8s and the image ask.
void ExpectGrpcHealth(TestServer& server, bool serving) {
  EXPECT_EQ(server.client().CheckHealth(""), absl::StatusOr<bool>(serving));
  EXPECT_EQ(server.client().CheckHealth(kDanceService), absl::StatusOr<bool>(serving));
}

std::unique_ptr<TestServer> StartGatedServer(const std::shared_ptr<LoadGate>& gate,
                                             service::ModelBackend* backend) {
  const ServiceTestEnv& env = FakeEnv();
  *backend = env.backend;
  backend->load_model = [inner = env.backend.load_model, gate](const std::string& dir,
                                                               const LoadOptions& options) {
    gate->Wait();
    return inner(dir, options);
  };
  return TestServer::Start(
      env,
      [](service::ServerConfig& c) {
        c.http_address = "127.0.0.1:0";
        c.drain_timeout = absl::Seconds(30);
      },
      backend, /*wait_for_model=*/false);
}

TEST(ServiceProbesTest, AliveWhileLoadingReadyOnlyWithAModelAndNotWhileDraining) {
  auto gate = std::make_shared<LoadGate>();
  service::ModelBackend backend;
  auto server = StartGatedServer(gate, &backend);
  ASSERT_NE(server, nullptr);
  const int ports[] = {server->server().metrics_port(), server->server().http_gateway()->port()};

  // Loading: alive, not ready, on both ports and in gRPC health.
  for (int port : ports) {
    const Probes loading = ProbesOf(port);
    EXPECT_EQ(loading.livez, std::make_pair(200, std::string("ok\n"))) << port;
    EXPECT_EQ(loading.readyz.first, 503) << port;
    EXPECT_EQ(loading.readyz.second, "not ready: the model is still loading\n") << port;
    EXPECT_EQ(loading.healthz, loading.readyz) << port;
  }
  ExpectGrpcHealth(*server, false);

  gate->Open();
  ASSERT_OK(server->server().WaitForModel(absl::Seconds(60)));
  for (int port : ports) {
    const Probes ready = ProbesOf(port);
    EXPECT_EQ(ready.livez.first, 200) << port;
    EXPECT_EQ(ready.readyz, std::make_pair(200, std::string("ok\n"))) << port;
    EXPECT_EQ(ready.healthz, ready.readyz) << port;
  }
  ExpectGrpcHealth(*server, true);

  // Draining with a stream in flight: not ready from the drain's start, still alive.
  const std::vector<float> music = MakeMusic(16, 7);
  ManualStream in_flight(server->client().channel());
  ASSERT_TRUE(in_flight.SendOptions(FeatureOptions()));
  ASSERT_TRUE(in_flight.SendFeatures(
      std::vector<float>(music.begin(), music.begin() + 4 * kMusicFeatureDim)));
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 1; }));
  std::thread drainer([&] { server->server().Drain(); });
  ASSERT_TRUE(WaitUntil([&] { return !server->server().serving(); }));
  for (int port : ports) {
    const Probes draining = ProbesOf(port);
    EXPECT_EQ(draining.livez.first, 200) << port;
    EXPECT_EQ(draining.readyz.first, 503) << port;
    EXPECT_TRUE(absl::StartsWith(draining.readyz.second, "not ready: draining")) << port;
    EXPECT_EQ(draining.healthz, draining.readyz) << port;
  }
  ExpectGrpcHealth(*server, false);

  ASSERT_TRUE(in_flight.SendFeatures(
      std::vector<float>(music.begin() + 4 * kMusicFeatureDim, music.end())));
  in_flight.CloseInput();
  EXPECT_TRUE(in_flight.Finish().ok());
  drainer.join();
}

// A Generate call of one token that holds its slot (its input stays open) until it is closed.
class HeldStream {
 public:
  HeldStream(v1::DanceService::Stub& stub, const std::string& token) {
    context_.AddMetadata("authorization", "Bearer " + token);
    stream_ = stub.Generate(&context_);
    stream_->Write(OptionsMessage(FeatureOptions()));
    stream_->Write(FeaturesMessage(MakeMusic(4, 3)));
  }
  ~HeldStream() { context_.TryCancel(); }  // a test that stopped early
  // The call's status once its input is closed (refused calls end at once).
  grpc::Status Finish() {
    stream_->WritesDone();
    v1::GenerateResponse response;
    while (stream_->Read(&response)) {
    }
    return stream_->Finish();
  }

 private:
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GenerateRequest, v1::GenerateResponse>> stream_;
};

TEST(ServiceTokenLimitTest, ATokenAtItsLimitIsRefusedAndAnotherTokenStillGetsIn) {
  TempDir dir("token-limit");
  const std::string tokens = dir.File("tokens");
  const std::string busy = "busy-token-0123456789", other = "other-token-abcdefghij";
  ASSERT_OK(WriteFileAtomically(tokens, busy + "\n" + other + "\n"));
  auto server = TestServer::Start(FakeEnv(), [&](service::ServerConfig& c) {
    c.auth_tokens_file = tokens;
    c.max_active_streams = 4;
    c.max_streams_per_token = 2;
  });
  ASSERT_NE(server, nullptr);
  service::Admission& admission = server->server().context().admission();
  HeldStream first(server->stub(), busy), second(server->stub(), busy);
  ASSERT_TRUE(WaitUntil([&] { return admission.held_by(busy) == 2; }));

  HeldStream third(server->stub(), busy);
  const grpc::Status refused = third.Finish();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.error_message().find("max_streams_per_token 2"), std::string::npos)
      << refused.error_message();
  EXPECT_NE(refused.error_message().find("already holds 2 streams"), std::string::npos)
      << refused.error_message();

  // Two slots are still free: the other token's stream runs to its end meanwhile.
  client::CallOptions call;
  call.bearer_token = other;
  const std::vector<float> music = MakeMusic(20, 5);
  auto stream = server->client().StartGenerate({}, MusicInput::Features(music), {}, call);
  ASSERT_OK_AND_ASSIGN(const client::GenerationResult result, server->client().Collect(*stream));
  EXPECT_EQ(result.codes_up, Offline(FakeEnv(), music).codes.up);
  EXPECT_EQ(server->server().context().metrics().rejections.Snapshot()["token_limit"], 1u);

  EXPECT_TRUE(first.Finish().ok());
  EXPECT_TRUE(second.Finish().ok());
  EXPECT_TRUE(WaitUntil([&] { return admission.held_by(busy) == 0; }));
}

TEST(ServiceTokenLimitTest, WithoutTokensTheLimitDoesNotApply) {
  auto server =
      TestServer::Start(FakeEnv(), [](service::ServerConfig& c) { c.max_streams_per_token = 1; });
  ASSERT_NE(server, nullptr);
  service::Admission& admission = server->server().context().admission();
  ManualStream holder(server->client().channel());
  ASSERT_TRUE(holder.SendOptions(FeatureOptions()));
  ASSERT_TRUE(holder.SendFeatures(MakeMusic(4, 3)));
  ASSERT_TRUE(
      WaitUntil([&] { return admission.held_by(service::Admission::kAnonymousClient) == 1; }));
  // Every caller is the one anonymous client: a limit of 1 would make the server serve one
  // stream at a time, so a second stream is admitted.
  auto second = server->client().StartGenerate({}, MusicInput::Features(MakeMusic(8, 4)));
  ASSERT_NE(second, nullptr);
  EXPECT_TRUE(server->client().Collect(*second).ok());
  holder.CloseInput();
  EXPECT_TRUE(holder.Finish().ok());
}

}  // namespace
}  // namespace bailando::testing
