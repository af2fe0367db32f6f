// The model repository (service/models/): the folder scan and the model selector, and, in
// process on the facade TEST DOUBLE (FakeRepositoryBackend: each version folder's start code
// offset makes its own codes), hot reload with streams in flight, failed versions, several models,
// the statuses of GenerateOptions.model, per-model health and the model metrics.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "service/models/model_repository.h"
#include "service/server.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando::testing {
namespace {

namespace fs = std::filesystem;
using service::ModelSelector;
using service::ModelVersionDir;
using ::testing::HasSubstr;

// ---- the folder tree and the selector ---------------------------------------------------------

TEST(ModelRepositoryScanTest, FindsNameVersionFoldersAndSkipsEverythingElse) {
  TempDir dir("repo-scan");
  const std::string root = dir.path();
  WriteFakeModelVersion(root + "/b/3", 0);
  WriteFakeModelVersion(root + "/a/2", 0);
  WriteFakeModelVersion(root + "/a/10", 0);
  for (const char* skipped : {"/a/02", "/a/0", "/a/x", "/a/.3-incoming", "/.hidden/1", "/c:d/1"}) {
    WriteFakeModelVersion(root + skipped, 0);
  }
  ASSERT_OK(WriteFileAtomically(root + "/a/4", "a file, not a folder"));
  ASSERT_OK(WriteFileAtomically(root + "/README", "not a model"));

  absl::StatusOr<std::vector<ModelVersionDir>> found = service::ScanModelRepository(root);
  ASSERT_OK(found.status());
  std::vector<std::string> names;
  for (const ModelVersionDir& v : *found) names.push_back(absl::StrCat(v.name, ":", v.version));
  EXPECT_EQ(names, (std::vector<std::string>{"a:2", "a:10", "b:3"}));
  EXPECT_EQ((*found)[0].path, root + "/a/2");
  EXPECT_EQ((*found)[0].bytes, 2);  // "0\n"
  EXPECT_FALSE((*found)[0].fingerprint.empty());

  EXPECT_THAT(service::ScanModelRepository(root + "/missing").status(),
              StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(service::ScanModelRepository(root + "/README").status(),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(ModelRepositoryScanTest, ParsesNameAndNameColonVersion) {
  absl::StatusOr<ModelSelector> empty = service::ParseModelSelector("", "options.model");
  ASSERT_OK(empty.status());
  EXPECT_EQ(empty->name, "");
  EXPECT_FALSE(empty->version.has_value());
  absl::StatusOr<ModelSelector> named = service::ParseModelSelector("demo-2.b_c", "m");
  ASSERT_OK(named.status());
  EXPECT_EQ(named->name, "demo-2.b_c");
  EXPECT_FALSE(named->version.has_value());
  absl::StatusOr<ModelSelector> versioned = service::ParseModelSelector("demo:12", "m");
  ASSERT_OK(versioned.status());
  EXPECT_EQ(versioned->name, "demo");
  EXPECT_EQ(versioned->version, 12);
  const std::vector<std::string> bad_names = {"demo:",
                                              "demo:0",
                                              "demo:x",
                                              "demo:-1",
                                              ":1",
                                              "de mo",
                                              ".demo",
                                              "a/b",
                                              std::string("demo\0", 5),
                                              std::string(200, 'm')};
  for (const std::string& bad : bad_names) {
    EXPECT_THAT(service::ParseModelSelector(bad, "options.model").status(),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("options.model")))
        << bad;
  }
}

// ---- the server on a repository ---------------------------------------------------------------

class ModelRepositoryServiceTest : public ::testing::Test {
 protected:
  ModelRepositoryServiceTest() {
    model_options_.step_delay = std::chrono::microseconds(300);
    backend_ = FakeRepositoryBackend(model_options_);
    env_ = MakeFakeEnv();
  }

  // A server on the repository, re-read only when the test asks (RequestModelReload).
  std::unique_ptr<TestServer> Start(const std::function<void(service::ServerConfig&)>& tweak = {},
                                    bool wait_for_model = true) {
    return TestServer::Start(
        *env_,
        [&](service::ServerConfig& c) {
          c.model_dir = "";
          c.model_repository = root_;
          c.model_poll_interval = absl::ZeroDuration();
          if (tweak) tweak(c);
        },
        &backend_, wait_for_model);
  }

  static v1::ListModelsResponse List(TestServer& server) {
    grpc::ClientContext context;
    v1::ListModelsResponse response;
    EXPECT_TRUE(server.stub().ListModels(&context, v1::ListModelsRequest(), &response).ok());
    return response;
  }
  // "name:version=STATE" per version, e.g. {"demo:1=UNLOADING", "demo:2=READY"}.
  static std::vector<std::string> States(TestServer& server) {
    std::vector<std::string> states;
    const v1::ListModelsResponse listed = List(server);
    for (const v1::ModelStatus& model : listed.models()) {
      for (const v1::ModelVersionStatus& v : model.versions()) {
        std::string state = v1::ModelVersionState_Name(v.state());
        states.push_back(absl::StrCat(model.name(), ":", v.version(), "=",
                                      state.substr(std::string("MODEL_VERSION_STATE_").size())));
      }
    }
    return states;
  }
  static bool WaitForStates(TestServer& server, const std::vector<std::string>& expected) {
    return WaitUntil([&] { return States(server) == expected; });
  }

  // Codes the version with this start code offset makes offline for `music`.
  DanceCodes OfflineCodes(int64_t offset, const std::vector<float>& music) const {
    FakeDanceModel model(FakeModelOptionsFor(model_options_, offset));
    return *model.Generate(music, static_cast<int64_t>(music.size() / kMusicFeatureDim), {});
  }

  // A whole feature stream for `model`; its result (codes, header) or its status.
  static absl::StatusOr<client::GenerationResult> Generate(TestServer& server,
                                                           const std::string& model,
                                                           const std::vector<float>& music) {
    ManualStream stream(server.NewChannel());
    v1::GenerateOptions options = FeatureOptions();
    options.set_model(model);
    stream.SendOptions(options);
    stream.SendFeatures(music);
    stream.CloseInput();
    const grpc::Status status = stream.Finish();
    if (!status.ok()) {
      return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                          status.error_message());
    }
    return stream.result();
  }

  static void ExpectCodes(const client::GenerationResult& result, const DanceCodes& expected) {
    EXPECT_EQ(result.codes_up, expected.up);
    EXPECT_EQ(result.codes_down, expected.down);
  }

  TempDir dir_{"model-repository"};
  const std::string root_ = dir_.path();
  FakeDanceModel::Options model_options_;
  service::ModelBackend backend_;
  std::shared_ptr<ServiceTestEnv> env_;
};

// The rollout of the issue: a new version dropped in while 4 streams run. Each stream ends with
// the codes of the version it began on, new streams get the new version, no call fails, and the
// old version unloads after its last stream.
TEST_F(ModelRepositoryServiceTest, NewVersionWhileFourStreamsRun) {
  WriteFakeModelVersion(root_ + "/demo/1", 0);
  auto server = Start();
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(States(*server), (std::vector<std::string>{"demo:1=READY"}));
  EXPECT_EQ(List(*server).default_model(), "demo");

  constexpr int kStreams = 4;
  std::vector<std::unique_ptr<ManualStream>> old_streams;
  std::vector<std::vector<float>> music;
  for (int i = 0; i < kStreams; ++i) {
    music.push_back(MakeMusic(24, 100 + i));
    old_streams.push_back(std::make_unique<ManualStream>(server->NewChannel()));
    ASSERT_TRUE(old_streams.back()->SendOptions(FeatureOptions()));
    // The first half; the stream waits for the rest.
    ASSERT_TRUE(old_streams.back()->SendFeatures(
        std::vector<float>(music[i].begin(), music[i].begin() + 12 * kMusicFeatureDim)));
    ASSERT_TRUE(old_streams.back()->WaitForMotion(1));
  }

  WriteFakeModelVersion(root_ + "/demo/2", 9);
  server->server().RequestModelReload();
  ASSERT_TRUE(WaitForStates(*server, {"demo:1=UNLOADING", "demo:2=READY"}));
  EXPECT_TRUE(*server->client().CheckHealth("bailando.v1.DanceService/demo"));

  const std::vector<float> new_music = MakeMusic(16, 7);
  absl::StatusOr<client::GenerationResult> fresh = Generate(*server, "", new_music);
  ASSERT_OK(fresh.status());
  EXPECT_EQ(fresh->header.model(), "demo");
  EXPECT_EQ(fresh->header.model_version(), 2);
  ExpectCodes(*fresh, OfflineCodes(9, new_music));
  EXPECT_NE(OfflineCodes(9, new_music).up, OfflineCodes(0, new_music).up);  // distinguishable

  for (int i = 0; i < kStreams; ++i) {
    ManualStream& stream = *old_streams[i];
    ASSERT_TRUE(stream.SendFeatures(
        std::vector<float>(music[i].begin() + 12 * kMusicFeatureDim, music[i].end())));
    stream.CloseInput();
    const grpc::Status status = stream.Finish();
    ASSERT_TRUE(status.ok()) << i << ": " << status.error_message();
    const client::GenerationResult result = stream.result();
    EXPECT_EQ(result.header.model_version(), 1) << i;
    ExpectCodes(result, OfflineCodes(0, music[i]));
  }
  old_streams.clear();
  EXPECT_TRUE(WaitForStates(*server, {"demo:2=READY"}));
  const auto [code, metrics] = HttpGet(server->server().metrics_port(), "/metrics");
  EXPECT_NE(metrics.find("bailando_model_versions{state=\"ready\"} 1"), std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("bailando_model_versions{state=\"unloading\"} 0"), std::string::npos);
}

// --model_poll_interval: a version dropped in is found without a signal.
TEST_F(ModelRepositoryServiceTest, PollingFindsANewVersion) {
  WriteFakeModelVersion(root_ + "/demo/1", 0);
  auto server =
      Start([](service::ServerConfig& c) { c.model_poll_interval = absl::Milliseconds(50); });
  ASSERT_NE(server, nullptr);
  WriteFakeModelVersion(root_ + "/demo/2", 1);
  EXPECT_TRUE(WaitForStates(*server, {"demo:2=READY"}));
}

// A corrupt version (and one over --max_model_bytes) never takes down what serves: the old one
// keeps serving, ListModels and the metric say why; once the folder is fixed it loads.
TEST_F(ModelRepositoryServiceTest, FailedVersionLeavesTheOldOneServing) {
  WriteFakeModelVersion(root_ + "/demo/1", 0);
  auto server = Start([](service::ServerConfig& c) { c.max_model_bytes = 100; });
  ASSERT_NE(server, nullptr);
  fs::create_directories(root_ + "/demo/2");
  ASSERT_OK(WriteFileAtomically(root_ + "/demo/2/" + kFakeModelFile, "corrupt weights"));
  server->server().RequestModelReload();
  ASSERT_TRUE(WaitForStates(*server, {"demo:1=READY", "demo:2=FAILED"}));
  const v1::ModelVersionStatus failed = List(*server).models(0).versions(1);
  EXPECT_THAT(failed.failure_reason(), HasSubstr("not a start code offset: 'corrupt weights'"));
  EXPECT_EQ(failed.memory_bytes(), 15);

  const std::vector<float> music = MakeMusic(10, 3);
  absl::StatusOr<client::GenerationResult> served = Generate(*server, "demo", music);
  ASSERT_OK(served.status());
  EXPECT_EQ(served->header.model_version(), 1);
  ExpectCodes(*served, OfflineCodes(0, music));
  EXPECT_THAT(
      Generate(*server, "demo:2", music).status(),
      StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("demo:2 failed to load: ")));
  const auto [code, metrics] = HttpGet(server->server().metrics_port(), "/metrics");
  EXPECT_NE(metrics.find("bailando_model_load_failures_total{model=\"demo\"} 1"), std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("bailando_model_versions{state=\"failed\"} 1"), std::string::npos);

  // Re-reading the same files does not retry them; an oversized version fails without loading.
  server->server().RequestModelReload();
  fs::create_directories(root_ + "/demo/3");
  ASSERT_OK(WriteFileAtomically(root_ + "/demo/3/" + kFakeModelFile, std::string(200, '1')));
  server->server().RequestModelReload();
  ASSERT_TRUE(WaitForStates(*server, {"demo:1=READY", "demo:2=FAILED", "demo:3=FAILED"}));
  EXPECT_THAT(List(*server).models(0).versions(2).failure_reason(),
              HasSubstr("its folder holds 200 bytes, over --max_model_bytes = 100"));

  // Fixed (the files change): the newest version that loads takes over.
  ASSERT_OK(WriteFileAtomically(root_ + "/demo/3/" + kFakeModelFile, "5\n"));
  server->server().RequestModelReload();
  ASSERT_TRUE(WaitForStates(*server, {"demo:2=FAILED", "demo:3=READY"}));
  ExpectCodes(*Generate(*server, "demo", music), OfflineCodes(5, music));
}

// Two models at once each give their own output; GetModelInfo and health are per model; a
// removed model unloads after its last stream and its health goes NOT_SERVING.
TEST_F(ModelRepositoryServiceTest, TwoModelsEachGiveTheirOwnOutput) {
  WriteFakeModelVersion(root_ + "/alpha/1", 0);
  WriteFakeModelVersion(root_ + "/beta/4", 3);
  auto server = Start([](service::ServerConfig& c) {
    c.default_model = "beta";
    c.http_address = "127.0.0.1:0";
  });
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(States(*server), (std::vector<std::string>{"alpha:1=READY", "beta:4=READY"}));
  // The gateway's GET /v1/models is ListModels as JSON; GET /v1/model?model= is GetModelInfo's.
  const int http_port = server->server().http_gateway()->port();
  const auto [models_code, models_json] = HttpGet(http_port, "/v1/models");
  EXPECT_EQ(models_code, 200);
  EXPECT_NE(models_json.find("\"name\":\"alpha\""), std::string::npos) << models_json;
  EXPECT_NE(models_json.find("\"state\":\"MODEL_VERSION_STATE_READY\""), std::string::npos);
  EXPECT_NE(models_json.find("\"defaultModel\":\"beta\""), std::string::npos);
  const auto [info_code, info_json] = HttpGet(http_port, "/v1/model?model=alpha:1");
  EXPECT_EQ(info_code, 200) << info_json;
  EXPECT_NE(info_json.find("\"name\":\"alpha\""), std::string::npos) << info_json;
  EXPECT_EQ(HttpGet(http_port, "/v1/model?model=nope").first, 404);
  const std::vector<float> music = MakeMusic(12, 5);
  const std::map<std::string, std::pair<std::string, int64_t>> asked = {{"", {"beta", 3}},
                                                                        {"alpha", {"alpha", 0}},
                                                                        {"alpha:1", {"alpha", 0}},
                                                                        {"beta:4", {"beta", 3}}};
  for (const auto& [model, expected] : asked) {
    absl::StatusOr<client::GenerationResult> result = Generate(*server, model, music);
    ASSERT_OK(result.status()) << model;
    EXPECT_EQ(result->header.model(), expected.first) << model;
    ExpectCodes(*result, OfflineCodes(expected.second, music));
  }
  grpc::ClientContext context;
  v1::GetModelInfoRequest request;
  request.set_model("alpha");
  v1::GetModelInfoResponse info;
  ASSERT_TRUE(server->stub().GetModelInfo(&context, request, &info).ok());
  EXPECT_EQ(info.name(), "alpha");
  EXPECT_EQ(info.model_version(), 1);
  EXPECT_EQ(info.default_start_code_up(), 5);
  EXPECT_EQ(server->client().GetModelInfo()->default_start_code_up(), 8);  // beta's, the default

  EXPECT_TRUE(*server->client().CheckHealth("bailando.v1.DanceService/alpha"));
  EXPECT_TRUE(*server->client().CheckHealth("bailando.v1.DanceService/beta"));
  // A stream on alpha outlives its folder: alpha unloads after it.
  ManualStream on_alpha(server->NewChannel());
  v1::GenerateOptions alpha_options = FeatureOptions();
  alpha_options.set_model("alpha");
  ASSERT_TRUE(on_alpha.SendOptions(alpha_options));
  ASSERT_TRUE(on_alpha.SendFeatures(
      std::vector<float>(music.begin(), music.begin() + 6 * kMusicFeatureDim)));
  ASSERT_TRUE(on_alpha.WaitForMotion(1));
  fs::remove_all(root_ + "/alpha");
  server->server().RequestModelReload();
  ASSERT_TRUE(WaitForStates(*server, {"alpha:1=UNLOADING", "beta:4=READY"}));
  ASSERT_TRUE(
      on_alpha.SendFeatures(std::vector<float>(music.begin() + 6 * kMusicFeatureDim, music.end())));
  on_alpha.CloseInput();
  ASSERT_TRUE(on_alpha.Finish().ok());
  ExpectCodes(on_alpha.result(), OfflineCodes(0, music));
  ASSERT_TRUE(WaitForStates(*server, {"beta:4=READY"}));
  EXPECT_TRUE(
      WaitUntil([&] { return !*server->client().CheckHealth("bailando.v1.DanceService/alpha"); }));
  EXPECT_TRUE(*server->client().CheckHealth("bailando.v1.DanceService"));
  EXPECT_THAT(Generate(*server, "alpha", music).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("available: beta:4")));
}

// What GenerateOptions.model answers: NOT_FOUND listing what is served, INVALID_ARGUMENT for a
// malformed name, UNAVAILABLE while the version asked for loads (the model's newest READY
// version serves meanwhile); and the start-up errors of the default model.
TEST_F(ModelRepositoryServiceTest, ModelNameErrorsTellTheClientWhatToDo) {
  WriteFakeModelVersion(root_ + "/demo/1", 0);
  auto gate = std::make_shared<LoadGate>();
  auto inner = backend_.load_model;
  backend_.load_model = [inner, gate](const std::string& dir, const LoadOptions& options) {
    if (fs::path(dir).filename() == "2") gate->Wait();
    return inner(dir, options);
  };
  auto server = Start();
  ASSERT_NE(server, nullptr);
  const std::vector<float> music = MakeMusic(6, 1);
  EXPECT_THAT(Generate(*server, "nope", music).status(),
              StatusIs(absl::StatusCode::kNotFound,
                       HasSubstr("options.model = 'nope': no model 'nope' (available: demo:1)")));
  EXPECT_THAT(
      Generate(*server, "demo:7", music).status(),
      StatusIs(absl::StatusCode::kNotFound, HasSubstr("demo:7 is not served (available: demo:1)")));
  EXPECT_THAT(Generate(*server, "demo:seven", music).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("options.model")));

  WriteFakeModelVersion(root_ + "/demo/2", 4);
  server->server().RequestModelReload();
  ASSERT_TRUE(WaitForStates(*server, {"demo:1=READY", "demo:2=LOADING"}));
  EXPECT_THAT(Generate(*server, "demo:2", music).status(),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("demo:2 is still loading")));
  EXPECT_EQ(Generate(*server, "demo", music)->header.model_version(), 1);
  gate->Open();
  ASSERT_TRUE(WaitForStates(*server, {"demo:2=READY"}));
  EXPECT_THAT(Generate(*server, "demo:1", music).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("available: demo:2")));
  server.reset();

  // Several models and no --default_model, or a default the repository does not have: the
  // start fails (bailando-server exits 1).
  WriteFakeModelVersion(root_ + "/other/1", 0);
  auto several = Start({}, /*wait_for_model=*/false);
  ASSERT_NE(several, nullptr);
  EXPECT_THAT(several->server().WaitForModel(absl::Seconds(30)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("--default_model")));
  several.reset();
  auto missing = Start([](service::ServerConfig& c) { c.default_model = "gone"; },
                       /*wait_for_model=*/false);
  ASSERT_NE(missing, nullptr);
  EXPECT_THAT(missing->server().WaitForModel(absl::Seconds(30)),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("--default_model 'gone' is not in the model repository")));
}

}  // namespace
}  // namespace bailando::testing
