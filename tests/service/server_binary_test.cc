// The bailando-server and bailando-client binaries as a container runs them: configuration from
// BAILANDO_* environment variables, the health probe, a generation, SIGTERM -> drain -> exit 0,
// and the start-up failures' exit codes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <thread>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando::testing {
namespace {

const std::string kServer = std::string(BAILANDO_BINARY_DIR) + "/bin/bailando-server";
const std::string kClient = std::string(BAILANDO_BINARY_DIR) + "/bin/bailando-client";

std::string ReadText(const std::string& path) { return ReadFile(path).value_or(""); }

// Runs `command` through the shell; returns its exit code.
int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Starts the server with `env` (NAME=VALUE...) added to its environment, stderr to `log`.
pid_t SpawnServer(const std::vector<std::string>& env, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    for (const std::string& kv : env) putenv(const_cast<char*>(kv.c_str()));
    FILE* f = std::freopen(log.c_str(), "w", stderr);
    (void)f;
    execl(kServer.c_str(), kServer.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

int WaitExit(pid_t pid, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

// Kills and reaps a spawned server when a failed assertion leaves the scope before the test
// stopped it (a live server would hold ctest's output pipe until the test's timeout).
class ServerGuard {
 public:
  explicit ServerGuard(pid_t pid) : pid_(pid) {}
  ~ServerGuard() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  ServerGuard(const ServerGuard&) = delete;
  ServerGuard& operator=(const ServerGuard&) = delete;
  void Release() { pid_ = 0; }

 private:
  pid_t pid_;
};

// The gRPC port the server logs once it listens ("" if it does not within WaitUntil's time).
std::string WaitForPort(const std::string& log) {
  std::string port;
  WaitUntil([&] {
    std::smatch match;
    const std::string text = ReadText(log);
    if (!std::regex_search(text, match, std::regex("listening on port ([0-9]+)"))) return false;
    port = match[1];
    return true;
  });
  return port;
}

class ServerBinaryTest : public ::testing::Test {
 protected:
  TempDir temp_{"server-binary"};
  const std::string dir_ = temp_.path();
};

TEST_F(ServerBinaryTest, EnvironmentConfiguredServerServesAndDrainsOnSigterm) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  const std::string log = dir_ + "/server.log";
  const pid_t pid = SpawnServer(
      {"BAILANDO_MODEL_DIR=" + env->model_dir, "BAILANDO_LISTEN=127.0.0.1:0",
       "BAILANDO_METRICS_LISTEN=", "BAILANDO_MAX_BATCH=3", "BAILANDO_DRAIN_TIMEOUT=20s"},
      log);
  ASSERT_GT(pid, 0);
  const std::string port = WaitForPort(log);
  ASSERT_FALSE(port.empty()) << ReadText(log);
  const std::string address = "127.0.0.1:" + port;
  EXPECT_NE(ReadText(log).find("max_batch=3"),
            std::string::npos);  // the env var, in the logged config
  EXPECT_NE(ReadText(log).find("metrics_address=(off)"), std::string::npos);
  ASSERT_TRUE(WaitUntil([&] {
    return Shell(kClient + " --quiet --health --server " + address) == 0;
  })) << ReadText(log);

  const std::vector<float> music = MakeMusic(20, 3);
  ASSERT_TRUE(WriteNpy(dir_ + "/music.npy", MakeNpy(absl::MakeConstSpan(music), {20, 438})).ok());
  EXPECT_EQ(Shell(absl::StrCat(kClient, " --quiet --server ", address, " --features ", dir_,
                               "/music.npy --out ", dir_, "/joints.npy")),
            0);
  absl::StatusOr<NpyArray> joints = ReadNpy(dir_ + "/joints.npy");
  ASSERT_TRUE(joints.ok()) << joints.status();
  EXPECT_EQ(joints->shape, (std::vector<int64_t>{160, 24, 3}));
  EXPECT_TRUE(
      JointsNear(joints->ToFloat(), Offline(*env, music).joints, env->joint_relative_tolerance));

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(WaitExit(pid, std::chrono::seconds(30)), 0) << ReadText(log);
  EXPECT_NE(ReadText(log).find("drained: every stream finished"), std::string::npos)
      << ReadText(log);
}

// TLS and bearer tokens from the command-line tools: the client's --tls --ca and --token-file
// reach a server started with BAILANDO_TLS_* and BAILANDO_AUTH_TOKENS_FILE; SIGHUP rotates the
// tokens; a refused token exits with the client's "rejected" code and health stays open.
TEST_F(ServerBinaryTest, TlsAndTokensFromTheCommandLineRotateOnSighup) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  const std::string log = dir_ + "/server.log", tokens = dir_ + "/tokens";
  ASSERT_TRUE(WriteFileAtomically(tokens, "old-token-0123456789\n").ok());
  ASSERT_TRUE(WriteFileAtomically(dir_ + "/old", "old-token-0123456789\n").ok());
  ASSERT_TRUE(WriteFileAtomically(dir_ + "/new", "new-token-0123456789\n").ok());
  const pid_t pid = SpawnServer(
      {"BAILANDO_MODEL_DIR=" + env->model_dir, "BAILANDO_LISTEN=127.0.0.1:0",
       "BAILANDO_METRICS_LISTEN=", "BAILANDO_TLS_CERT_FILE=" + TestDataPath("tls/server.pem"),
       "BAILANDO_TLS_KEY_FILE=" + TestDataPath("tls/server.key"),
       "BAILANDO_AUTH_TOKENS_FILE=" + tokens},
      log);
  ASSERT_GT(pid, 0);
  const std::string port = WaitForPort(log);
  ASSERT_FALSE(port.empty()) << ReadText(log);
  const std::string client = absl::StrCat(kClient, " --quiet --server localhost:", port,
                                          " --tls --ca ", TestDataPath("tls/ca.pem"));
  ASSERT_TRUE(WaitUntil([&] { return Shell(client + " --health") == 0; })) << ReadText(log);
  EXPECT_EQ(Shell(client + " --info --token-file " + dir_ + "/old > /dev/null"), 0);
  EXPECT_NE(Shell(client + " --info > /dev/null 2>&1"), 0) << "no token";
  EXPECT_NE(Shell(absl::StrCat(kClient, " --quiet --server localhost:", port, " --health")), 0)
      << "plaintext to a TLS server";

  ASSERT_TRUE(WriteFileAtomically(tokens, "new-token-0123456789\n").ok());
  ASSERT_EQ(kill(pid, SIGHUP), 0);
  ASSERT_TRUE(WaitUntil([&] {
    return ReadText(log).find("SIGHUP: auth tokens reloaded") != std::string::npos;
  })) << ReadText(log);
  EXPECT_NE(Shell(client + " --info --token-file " + dir_ + "/old > /dev/null 2>&1"), 0);
  EXPECT_EQ(Shell(client + " --info --token-file " + dir_ + "/new > /dev/null"), 0);
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(WaitExit(pid, std::chrono::seconds(30)), 0) << ReadText(log);
}

// BAILANDO_PRECISION: the server logs the precision it runs (and, when bf16 falls back on a CPU
// without it, why), GetModelInfo reports it, and the client's --info prints it.
TEST_F(ServerBinaryTest, PrecisionFromTheEnvironmentIsLoggedAndReported) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  struct Case {
    std::vector<std::string> env;
    std::string log_line;  // what the server logs
    std::string info;      // what `bailando-client --info` prints
  };
  const Case cases[] = {
      {{}, "precision: fp32\n", "precision fp32;"},
      // bf16 hidden: fp32 runs, and the reason says that bf16 was asked for.
      {{"BAILANDO_PRECISION=bf16", "BAILANDO_CPU_NO_BF16=1"},
       "precision: fp32 (bf16 requested",
       "precision fp32 (bf16 requested"},
      {{"BAILANDO_PRECISION=int8"}, "precision: int8\n", "precision int8;"},
  };
  for (size_t i = 0; i < std::size(cases); ++i) {
    const Case& c = cases[i];
    SCOPED_TRACE(c.log_line);
    // A log per server: WaitForPort must not read the previous server's port.
    const std::string log = absl::StrCat(dir_, "/precision", i, ".log");
    const std::string info = absl::StrCat(dir_, "/info", i, ".txt");
    std::vector<std::string> vars = {"BAILANDO_MODEL_DIR=" + env->model_dir,
                                     "BAILANDO_LISTEN=127.0.0.1:0", "BAILANDO_METRICS_LISTEN="};
    vars.insert(vars.end(), c.env.begin(), c.env.end());
    const pid_t pid = SpawnServer(vars, log);
    ASSERT_GT(pid, 0);
    ServerGuard guard(pid);
    const std::string port = WaitForPort(log);
    ASSERT_FALSE(port.empty()) << ReadText(log);
    const std::string client = absl::StrCat(kClient, " --quiet --server 127.0.0.1:", port);
    ASSERT_TRUE(WaitUntil([&] { return Shell(client + " --health") == 0; })) << ReadText(log);
    EXPECT_NE(ReadText(log).find(c.log_line), std::string::npos) << ReadText(log);
    EXPECT_EQ(Shell(client + " --info > " + info), 0);
    EXPECT_NE(ReadText(info).find(c.info), std::string::npos) << ReadText(info);
    ASSERT_EQ(kill(pid, SIGTERM), 0);
    EXPECT_EQ(WaitExit(pid, std::chrono::seconds(30)), 0) << ReadText(log);
    guard.Release();  // WaitExit reaped it
  }
}

// A copy of the model folder `from` at `to` whose default start codes are moved by one: the
// same weights, other codes for the same music.
void CopyModelWithOtherStartCodes(const std::string& from, const std::string& to) {
  std::filesystem::copy(from, to, std::filesystem::copy_options::recursive);
  nlohmann::json config = nlohmann::json::parse(*ReadFile(to + "/config.json"));
  const int64_t codebook = config["structure"]["up_half"]["l_bins"];
  config["default_start_codes"]["up"] =
      (config["default_start_codes"]["up"].get<int64_t>() + 1) % codebook;
  ASSERT_TRUE(WriteFileAtomically(to + "/config.json", config.dump(2)).ok());
}

std::vector<std::string> VersionStates(v1::DanceService::Stub& stub) {
  grpc::ClientContext context;
  v1::ListModelsResponse response;
  std::vector<std::string> states;
  if (!stub.ListModels(&context, v1::ListModelsRequest(), &response).ok()) return states;
  for (const v1::ModelStatus& model : response.models()) {
    for (const v1::ModelVersionStatus& version : model.versions()) {
      states.push_back(absl::StrCat(model.name(), ":", version.version(), "=",
                                    v1::ModelVersionState_Name(version.state())));
    }
  }
  return states;
}

// The rollout of docs/deployment.md on the binary: a repository with tiny/1, a stream running on
// it; version 2 is staged beside it, moved into place and SIGHUP re-reads the repository. New
// streams get version 2 (its own offline codes), the running one ends with version 1's, and
// version 1 unloads after it. ListModels and GET /v1/models show the states.
TEST_F(ServerBinaryTest, ModelRepositoryRolloutOnSighup) {
  std::shared_ptr<ServiceTestEnv> env = MakeTinyModelEnv();
  ASSERT_NE(env, nullptr);
  const std::string repository = dir_ + "/repository";
  std::filesystem::create_directories(repository + "/tiny");
  std::filesystem::copy(env->model_dir, repository + "/tiny/1",
                        std::filesystem::copy_options::recursive);
  const std::string log = dir_ + "/repository.log";
  // No polling: only SIGHUP re-reads the repository.
  const pid_t pid = SpawnServer({"BAILANDO_MODEL_REPOSITORY=" + repository,
                                 "BAILANDO_MODEL_POLL_INTERVAL=0", "BAILANDO_LISTEN=127.0.0.1:0",
                                 "BAILANDO_METRICS_LISTEN=", "BAILANDO_HTTP_LISTEN=127.0.0.1:0"},
                                log);
  ASSERT_GT(pid, 0);
  ServerGuard guard(pid);
  const std::string port = WaitForPort(log);
  ASSERT_FALSE(port.empty()) << ReadText(log);
  auto channel = grpc::CreateChannel("127.0.0.1:" + port, grpc::InsecureChannelCredentials());
  auto stub = v1::DanceService::NewStub(channel);
  ASSERT_TRUE(WaitUntil([&] {
    return VersionStates(*stub) == std::vector<std::string>{"tiny:1=MODEL_VERSION_STATE_READY"};
  })) << ReadText(log);

  const std::vector<float> music = MakeMusic(24, 11);
  const auto part = [&](int from, int to) {
    return std::vector<float>(music.begin() + from * kMusicFeatureDim,
                              music.begin() + to * kMusicFeatureDim);
  };
  ManualStream running(channel);
  ASSERT_TRUE(running.SendOptions(FeatureOptions()));
  ASSERT_TRUE(running.SendFeatures(part(0, 12)));
  // The header (sent at once for feature input): the stream has begun on version 1.
  ASSERT_TRUE(WaitUntil([&] { return !running.responses().empty(); }));
  EXPECT_EQ(running.responses()[0].header().model_version(), 1);

  CopyModelWithOtherStartCodes(env->model_dir, repository + "/.tiny-2-incoming");
  std::filesystem::rename(repository + "/.tiny-2-incoming", repository + "/tiny/2");
  ASSERT_EQ(kill(pid, SIGHUP), 0);
  ASSERT_TRUE(WaitUntil([&] {
    return VersionStates(*stub) == std::vector<std::string>{"tiny:1=MODEL_VERSION_STATE_UNLOADING",
                                                            "tiny:2=MODEL_VERSION_STATE_READY"};
  })) << ReadText(log);
  std::smatch match;
  const std::string text = ReadText(log);
  ASSERT_TRUE(
      std::regex_search(text, match, std::regex("HTTP gateway listening on port ([0-9]+)")));
  const auto [code, json] = HttpGet(std::stoi(match[1]), "/v1/models");
  EXPECT_EQ(code, 200);
  EXPECT_NE(json.find("{\"version\":\"2\",\"state\":\"MODEL_VERSION_STATE_READY\""),
            std::string::npos)
      << json;

  // bailando-client --models lists the same; --model picks a version.
  const std::string client = absl::StrCat(kClient, " --server 127.0.0.1:", port);
  EXPECT_EQ(Shell(client + " --models > " + dir_ + "/models.txt"), 0);
  EXPECT_NE(ReadText(dir_ + "/models.txt").find("tiny:1 UNLOADING"), std::string::npos)
      << ReadText(dir_ + "/models.txt");
  EXPECT_NE(ReadText(dir_ + "/models.txt").find("tiny:2 READY fp32"), std::string::npos);
  EXPECT_EQ(Shell(client + " --info --model tiny:2 > " + dir_ + "/info.txt"), 0);
  EXPECT_NE(ReadText(dir_ + "/info.txt").find("model tiny version 2"), std::string::npos)
      << ReadText(dir_ + "/info.txt");
  EXPECT_NE(Shell(client + " --quiet --info --model tiny:1 2> " + dir_ + "/gone.txt"), 0);
  EXPECT_NE(ReadText(dir_ + "/gone.txt").find("available: tiny:2"), std::string::npos)
      << ReadText(dir_ + "/gone.txt");

  absl::StatusOr<std::shared_ptr<DanceModel>> version2 = DanceModel::Load(repository + "/tiny/2");
  ASSERT_TRUE(version2.ok()) << version2.status();
  ManualStream fresh(channel);
  ASSERT_TRUE(fresh.SendOptions(FeatureOptions()));
  ASSERT_TRUE(fresh.SendFeatures(music));
  fresh.CloseInput();
  ASSERT_TRUE(fresh.Finish().ok());
  const client::GenerationResult fresh_result = fresh.result();
  EXPECT_EQ(fresh_result.header.model(), "tiny");
  EXPECT_EQ(fresh_result.header.model_version(), 2);
  const DanceCodes codes2 = *(*version2)->Generate(music, 24, {});
  EXPECT_EQ(fresh_result.codes_up, codes2.up);
  EXPECT_EQ(fresh_result.codes_down, codes2.down);

  ASSERT_TRUE(running.SendFeatures(part(12, 24)));
  running.CloseInput();
  const grpc::Status status = running.Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  const client::GenerationResult result = running.result();
  EXPECT_EQ(result.header.model_version(), 1);
  const OfflineResult offline = Offline(*env, music);
  EXPECT_EQ(result.codes_up, offline.codes.up);
  EXPECT_EQ(result.codes_down, offline.codes.down);
  EXPECT_NE(offline.codes.up, codes2.up);
  EXPECT_TRUE(WaitUntil([&] {
    return VersionStates(*stub) == std::vector<std::string>{"tiny:2=MODEL_VERSION_STATE_READY"};
  })) << ReadText(log);
  EXPECT_NE(ReadText(log).find("model tiny:1: unloaded"), std::string::npos) << ReadText(log);

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(WaitExit(pid, std::chrono::seconds(30)), 0) << ReadText(log);
  guard.Release();
}

TEST_F(ServerBinaryTest, BadConfigurationExits2AndAnUnloadableModelExits1) {
  const std::string log = dir_ + "/bad.log";
  EXPECT_EQ(WaitExit(SpawnServer({"BAILANDO_MODEL_DIR=/nowhere", "BAILANDO_MAX_BATCH=0"}, log),
                     std::chrono::seconds(30)),
            2);
  EXPECT_NE(ReadText(log).find("max_batch = 0"), std::string::npos) << ReadText(log);
  EXPECT_EQ(WaitExit(SpawnServer({"BAILANDO_MAX_BATCH=lots"}, log), std::chrono::seconds(30)), 2);
  EXPECT_NE(ReadText(log).find("BAILANDO_MAX_BATCH='lots'"), std::string::npos) << ReadText(log);
  EXPECT_EQ(WaitExit(SpawnServer({"BAILANDO_MODEL_DIR=/nowhere", "BAILANDO_PRECISION=fp16"}, log),
                     std::chrono::seconds(30)),
            2);
  EXPECT_NE(ReadText(log).find("precision \"fp16\""), std::string::npos) << ReadText(log);
  EXPECT_EQ(WaitExit(SpawnServer({"BAILANDO_MODEL_DIR=" + dir_ + "/no-model",
                                  "BAILANDO_LISTEN=127.0.0.1:0", "BAILANDO_METRICS_LISTEN="},
                                 log),
                     std::chrono::seconds(60)),
            1);
  EXPECT_NE(ReadText(log).find("loading the model"), std::string::npos) << ReadText(log);
}

}  // namespace
}  // namespace bailando::testing
