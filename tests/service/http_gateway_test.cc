// The HTTP/JSON gateway over plain HTTP (cpp-httplib's client): the same codes and joints as
// gRPC for the same input, each error status, a disconnect that frees the slot, the query
// parameter mapping, CORS and the static page.
#include "service/http/http_gateway.h"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/common/file_io.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/grpc_test_support.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

// After the project's headers: httplib's <resolv.h> defines the macro _res, a parameter name in
// Eigen's headers (which the motion layer's rest skeleton includes).
#include <httplib.h>  // NOLINT(build/include_order)

namespace bailando::testing {
namespace {

using service::GenerateOptionsFromQuery;

// The server's gateway on 127.0.0.1:0, plus whatever the test changes.
std::unique_ptr<TestServer> StartWithGateway(
    const ServiceTestEnv& env, const std::function<void(service::ServerConfig&)>& tweak = {},
    const service::ModelBackend* backend = nullptr) {
  return TestServer::Start(
      env,
      [&](service::ServerConfig& config) {
        config.http_address = "127.0.0.1:0";
        if (tweak) tweak(config);
      },
      backend);
}

int HttpPort(TestServer& server) { return server.server().http_gateway()->port(); }

template <class Message>
Message ParseJson(const std::string& json) {
  Message message;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &message);
  EXPECT_TRUE(status.ok()) << status.ToString() << " in " << json.substr(0, 200);
  return message;
}

// The NDJSON lines of a /v1/generate response.
std::vector<std::string> Lines(const std::string& body) {
  return absl::StrSplit(body, '\n', absl::SkipEmpty());
}

// The error object's code ("" if the body is not an API error).
std::string ErrorCode(const std::string& body) {
  const size_t at = body.find("\"code\":\"");
  if (at == std::string::npos) return "";
  const size_t start = at + 8;
  return body.substr(start, body.find('"', start) - start);
}

// The gRPC result of the same audio and options, for comparison.
client::GenerationResult GrpcResult(TestServer& server, const std::string& audio,
                                    const v1::GenerateOptions& options) {
  v1::GenerateOptions with_input = options;
  with_input.set_input(v1::INPUT_KIND_AUDIO);
  std::vector<v1::GenerateResponse> responses;
  const grpc::Status status =
      RunGenerate(server.stub(), {OptionsMessage(with_input), AudioMessage(audio)}, &responses);
  EXPECT_TRUE(status.ok()) << status.error_message();
  client::GenerationResult result;
  for (const v1::GenerateResponse& response : responses) {
    if (response.has_motion()) {
      const v1::MotionChunk& chunk = response.motion();
      result.codes_up.insert(result.codes_up.end(), chunk.codes_up().begin(),
                             chunk.codes_up().end());
      result.codes_down.insert(result.codes_down.end(), chunk.codes_down().begin(),
                               chunk.codes_down().end());
      result.joints.insert(result.joints.end(), chunk.joints().begin(), chunk.joints().end());
    }
  }
  return result;
}

TEST(GenerateOptionsFromQueryTest, MapsFieldNamesNestingEnumsAndNumbers) {
  absl::StatusOr<v1::GenerateOptions> options = GenerateOptionsFromQuery({
      {"shift", "15"},
      {"latency_mode", "LATENCY_MODE_LOW"},
      {"startCodeUp", "7"},
      {"start_code_down", "9"},
      {"output.rotations", "true"},
      {"output.omitCodes", "0"},
      {"temperature", "0.5"},
      {"seed", "18446744073709551615"},
  });
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->shift(), 15);
  EXPECT_EQ(options->latency_mode(), v1::LATENCY_MODE_LOW);
  EXPECT_EQ(options->start_code_up(), 7);
  EXPECT_EQ(options->start_code_down(), 9);
  EXPECT_TRUE(options->output().rotations());
  EXPECT_FALSE(options->output().omit_codes());
  EXPECT_FLOAT_EQ(options->temperature(), 0.5f);
  EXPECT_EQ(options->seed(), 18446744073709551615ull);

  absl::StatusOr<v1::GenerateOptions> whole =
      GenerateOptionsFromQuery({{"options", R"({"shift": 3, "topK": 5})"}, {"shift", "4"}});
  ASSERT_TRUE(whole.ok()) << whole.status();
  EXPECT_EQ(whole->shift(), 4);  // a parameter overrides the JSON
  EXPECT_EQ(whole->top_k(), 5);
  EXPECT_EQ(GenerateOptionsFromQuery({{"latency_mode", "2"}})->latency_mode(),
            v1::LATENCY_MODE_LOW);
}

TEST(GenerateOptionsFromQueryTest, NamesTheParameterItCannotTake) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"shfit", "1"},
      {"shift", "fifteen"},
      {"output.rotations", "yes"},
      {"output", "true"},
      {"shift.x", "1"},
      {"latency_mode", "FAST"},
      {"options", "[1, 2]"},
      {"options", "{\"nope\":1}"},
      {"output.nope", "1"},
      {"start_code_up", "1.5"},
  };
  for (const auto& [name, value] : bad) {
    absl::StatusOr<v1::GenerateOptions> options = GenerateOptionsFromQuery({{name, value}});
    ASSERT_FALSE(options.ok()) << name << "=" << value;
    EXPECT_EQ(options.status().code(), absl::StatusCode::kInvalidArgument);
    const std::string expected = name == "options" ? "options" : name.substr(0, name.find('.'));
    EXPECT_NE(options.status().message().find(expected), std::string::npos)
        << name << "=" << value << ": " << options.status().message();
  }
}

TEST(HttpStatusForTest, MapsEveryGrpcCode) {
  using grpc::StatusCode;
  const std::vector<std::pair<StatusCode, int>> expected = {
      {StatusCode::OK, 200},
      {StatusCode::CANCELLED, 499},
      {StatusCode::UNKNOWN, 500},
      {StatusCode::INVALID_ARGUMENT, 400},
      {StatusCode::DEADLINE_EXCEEDED, 504},
      {StatusCode::NOT_FOUND, 404},
      {StatusCode::ALREADY_EXISTS, 500},
      {StatusCode::PERMISSION_DENIED, 403},
      {StatusCode::RESOURCE_EXHAUSTED, 429},
      {StatusCode::FAILED_PRECONDITION, 400},
      {StatusCode::ABORTED, 500},
      {StatusCode::OUT_OF_RANGE, 400},
      {StatusCode::UNIMPLEMENTED, 501},
      {StatusCode::INTERNAL, 500},
      {StatusCode::UNAVAILABLE, 503},
      {StatusCode::DATA_LOSS, 500},
      {StatusCode::UNAUTHENTICATED, 401},
  };
  ASSERT_EQ(expected.size(), 17u);  // every code gRPC defines
  for (const auto& [code, status] : expected) {
    EXPECT_EQ(service::HttpStatusFor(code), status) << "gRPC code " << static_cast<int>(code);
  }
}

class HttpGatewayTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::shared_ptr<ServiceTestEnv> Env() {
    return GetParam() == "fake" ? MakeFakeEnv() : MakeTinyModelEnv();
  }
};

INSTANTIATE_TEST_SUITE_P(Envs, HttpGatewayTest, ::testing::Values("fake", "tiny"),
                         [](const auto& info) { return info.param; });

TEST_P(HttpGatewayTest, GenerateStreamsTheSameDanceAsGrpc) {
  std::shared_ptr<ServiceTestEnv> env = Env();
  ASSERT_NE(env, nullptr);
  auto server = StartWithGateway(*env);
  httplib::Client http("127.0.0.1", HttpPort(*server));
  for (const std::string& query :
       {std::string("shift=0"), std::string("shift=3&latency_mode=LATENCY_MODE_LOW"),
        std::string("temperature=0.8&top_k=5&seed=11&output.rotations=true")}) {
    SCOPED_TRACE(query);
    httplib::Result result = http.Post(("/v1/generate?" + query).c_str(), env->audio, "audio/flac");
    ASSERT_TRUE(result) << httplib::to_string(result.error());
    ASSERT_EQ(result->status, 200) << result->body;
    EXPECT_EQ(result->get_header_value("Content-Type"), "application/x-ndjson");
    const std::vector<std::string> lines = Lines(result->body);
    ASSERT_GE(lines.size(), 3u);
    std::vector<v1::GenerateResponse> responses;
    for (const std::string& line : lines) {
      responses.push_back(ParseJson<v1::GenerateResponse>(line));
    }
    ASSERT_TRUE(responses.front().has_header());
    ASSERT_TRUE(responses.back().has_summary());

    absl::StatusOr<v1::GenerateOptions> options = GenerateOptionsFromQuery([&] {
      std::multimap<std::string, std::string> params;
      for (absl::string_view pair : absl::StrSplit(query, '&')) {
        std::pair<std::string, std::string> kv = absl::StrSplit(pair, '=');
        params.insert(kv);
      }
      return params;
    }());
    ASSERT_TRUE(options.ok());
    const client::GenerationResult expected = GrpcResult(*server, env->audio, *options);
    std::vector<int64_t> up, down;
    std::vector<float> joints, rotations;
    int64_t next_frame = 0;
    for (const v1::GenerateResponse& response : responses) {
      if (!response.has_motion()) continue;
      EXPECT_EQ(response.motion().first_frame(), next_frame);
      next_frame += response.motion().num_frames();
      up.insert(up.end(), response.motion().codes_up().begin(), response.motion().codes_up().end());
      down.insert(down.end(), response.motion().codes_down().begin(),
                  response.motion().codes_down().end());
      joints.insert(joints.end(), response.motion().joints().begin(),
                    response.motion().joints().end());
      rotations.insert(rotations.end(), response.motion().local_rotations().begin(),
                       response.motion().local_rotations().end());
    }
    EXPECT_EQ(up, expected.codes_up);
    EXPECT_EQ(down, expected.codes_down);
    // protobuf's JSON printing of float32 round-trips exactly.
    EXPECT_EQ(joints, expected.joints);
    EXPECT_EQ(next_frame, responses.back().summary().frames());
    EXPECT_EQ(rotations.empty(), query.find("rotations") == std::string::npos);
  }
}

TEST_P(HttpGatewayTest, ModelFeaturesAndExportMatchGrpc) {
  std::shared_ptr<ServiceTestEnv> env = Env();
  ASSERT_NE(env, nullptr);
  auto server = StartWithGateway(*env);
  httplib::Client http("127.0.0.1", HttpPort(*server));

  httplib::Result model = http.Get("/v1/model");
  ASSERT_TRUE(model);
  ASSERT_EQ(model->status, 200) << model->body;
  v1::GetModelInfoResponse expected_info;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(server->stub().GetModelInfo(&context, {}, &expected_info).ok());
  }
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(
      ParseJson<v1::GetModelInfoResponse>(model->body), expected_info));

  httplib::Result features =
      http.Post("/v1/features?profile=FEATURE_PROFILE_7_5_FPS", env->audio, "audio/flac");
  ASSERT_TRUE(features);
  ASSERT_EQ(features->status, 200) << features->body.substr(0, 300);
  v1::ExtractFeaturesRequest features_request;
  features_request.set_audio(env->audio);
  v1::ExtractFeaturesResponse expected_features;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(
        server->stub().ExtractFeatures(&context, features_request, &expected_features).ok());
  }
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(
      ParseJson<v1::ExtractFeaturesResponse>(features->body), expected_features));

  if (env->name != "tiny") return;  // the test double has no rest skeleton to export
  const client::GenerationResult dance = GrpcResult(*server, env->audio, {});
  std::string codes_json = "{\"codes\":{\"up\":[";
  for (size_t i = 0; i < dance.codes_up.size(); ++i)
    absl::StrAppend(&codes_json, i ? "," : "", dance.codes_up[i]);
  codes_json += "],\"down\":[";
  for (size_t i = 0; i < dance.codes_down.size(); ++i)
    absl::StrAppend(&codes_json, i ? "," : "", dance.codes_down[i]);
  codes_json += "]}}";
  for (const auto& [format, kind] :
       {std::pair<std::string, v1::DanceFileFormat>{"glb", v1::DANCE_FILE_FORMAT_GLB},
        {"bvh", v1::DANCE_FILE_FORMAT_BVH}}) {
    httplib::Result file =
        http.Post(("/v1/export?format=" + format).c_str(), codes_json, "application/json");
    ASSERT_TRUE(file);
    ASSERT_EQ(file->status, 200) << file->body.substr(0, 300);
    v1::ExportDanceRequest request;
    request.set_format(kind);
    request.mutable_codes()->mutable_up()->Add(dance.codes_up.begin(), dance.codes_up.end());
    request.mutable_codes()->mutable_down()->Add(dance.codes_down.begin(), dance.codes_down.end());
    v1::ExportDanceResponse expected;
    grpc::ClientContext context;
    ASSERT_TRUE(server->stub().ExportDance(&context, request, &expected).ok());
    EXPECT_EQ(file->body, expected.data()) << format;
    EXPECT_EQ(file->get_header_value("Content-Type"),
              format == "bvh" ? "text/plain; charset=utf-8" : "model/gltf-binary");
    EXPECT_EQ(file->get_header_value("X-Bailando-Frames"), absl::StrCat(expected.num_frames()));
  }
}

// Each way a request fails has its HTTP status and the gRPC code's name in a JSON body.
TEST(HttpGatewayErrorTest, EachFailureHasItsStatusAndCode) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  TempDir dir("http-errors");
  const std::string token = "gateway-token-0123456789";
  ASSERT_TRUE(WriteFileAtomically(dir.File("tokens"), token + "\n").ok());
  auto server = StartWithGateway(*env, [&](service::ServerConfig& c) {
    c.max_audio_bytes = 64 * 100;
    c.max_stream_duration = absl::Milliseconds(700);
    c.auth_tokens_file = dir.File("tokens");
  });
  httplib::Client http("127.0.0.1", HttpPort(*server));
  const httplib::Headers auth = {{"Authorization", "Bearer " + token}};
  const auto expect = [&](httplib::Result result, int status, const std::string& code) {
    ASSERT_TRUE(result) << httplib::to_string(result.error());
    EXPECT_EQ(result->status, status) << result->body;
    EXPECT_EQ(ErrorCode(result->body), code) << result->body;
    EXPECT_EQ(result->get_header_value("Content-Type"), "application/json");
  };

  // 401: no token, a wrong one; the right one passes.
  expect(http.Get("/v1/model"), 401, "UNAUTHENTICATED");
  expect(http.Get("/v1/model", {{"Authorization", "Bearer wrong-token-000000000000"}}), 401,
         "UNAUTHENTICATED");
  httplib::Result model = http.Get("/v1/model", auth);
  ASSERT_TRUE(model);
  EXPECT_EQ(model->status, 200) << model->body;

  // 400: options the service refuses, a parameter that is no option, a form instead of the file,
  // bodies that are not what the route reads (never a 500).
  expect(http.Post("/v1/generate?shift=9999", auth, env->audio, "audio/flac"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/generate?shfit=1", auth, env->audio, "audio/flac"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/generate?input=INPUT_KIND_FEATURES", auth, env->audio, "audio/flac"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=bvh", auth, "not json", "application/json"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=bvh", auth, "\x01\xff{", "application/octet-stream"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=bvh", auth, "[1, 2]", "application/json"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=bvh", auth, "{\"codes\": \"x\"}", "application/json"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/generate?options=%5B", auth, env->audio, "audio/flac"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/features?profile=NOPE", auth, env->audio, "audio/flac"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=bvh", auth, "", "application/json"), 400,
         "INVALID_ARGUMENT");  // neither joints nor codes
  expect(http.Post("/v1/generate", auth, "BAD audio", "audio/flac"), 400, "INVALID_ARGUMENT");
  expect(http.Post("/v1/generate", auth, "", "audio/flac"), 400, "INVALID_ARGUMENT");
  expect(http.Post("/v1/features", auth, "BAD audio", "audio/flac"), 400, "INVALID_ARGUMENT");
  httplib::Result not_json = http.Post("/v1/export", auth, "not json", "application/json");
  ASSERT_TRUE(not_json);
  EXPECT_NE(not_json->body.find("not an ExportDanceRequest as JSON"), std::string::npos)
      << not_json->body;
  expect(http.Get("/v1/generate?seed=%FF%FE"), 404, "NOT_FOUND");  // no GET route
  expect(http.Post("/v1/generate?seed=%FF%FE", auth, env->audio, "audio/flac"), 400,
         "INVALID_ARGUMENT");

  // 413: audio over the limit, by its declared length or as it streams (chunked, no length).
  const std::string too_long(64 * 200, 'a');
  expect(http.Post("/v1/generate", auth, too_long, "audio/flac"), 413, "INVALID_ARGUMENT");
  expect(http.Post("/v1/features", auth, too_long, "audio/flac"), 413, "INVALID_ARGUMENT");
  const auto chunked = [&](const std::string& path) {
    httplib::Client streaming("127.0.0.1", HttpPort(*server));
    return streaming.Post(
        path, auth,
        [&](size_t offset, httplib::DataSink& sink) {
          if (offset >= too_long.size()) {
            sink.done();
            return true;
          }
          return sink.write(too_long.data() + offset,
                            std::min<size_t>(1000, too_long.size() - offset));
        },
        "audio/flac");
  };
  expect(chunked("/v1/generate"), 413, "INVALID_ARGUMENT");
  expect(chunked("/v1/features"), 413, "INVALID_ARGUMENT");
  httplib::MultipartFormDataItems form = {{"audio", env->audio, "a.flac", "audio/flac"}};
  expect(http.Post("/v1/generate", auth, form), 400, "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=gif", auth, "{}", "application/json"), 400,
         "INVALID_ARGUMENT");
  expect(http.Post("/v1/export?format=bvh", auth, "{\"joints\": 3}", "application/json"), 400,
         "INVALID_ARGUMENT");
  expect(http.Get("/v1/nothing", auth), 404, "NOT_FOUND");

  // 504: the stream passes max_stream_duration (the fake front end's "SLOW" audio takes a minute).
  expect(http.Post("/v1/generate", auth, "SLOW" + env->audio.substr(4), "audio/flac"), 504,
         "DEADLINE_EXCEEDED");
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 0; }));
}

// 429 and 503 (without tokens: the stream that holds the slot is a plain gRPC one).
TEST(HttpGatewayErrorTest, AFullOrDrainingServerSays429Or503) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = StartWithGateway(*env, [&](service::ServerConfig& c) {
    c.max_active_streams = 1;
    c.max_queued_streams = 0;
  });
  httplib::Client http("127.0.0.1", HttpPort(*server));
  const httplib::Headers auth;
  const auto expect = [&](const httplib::Result& result, int status, const std::string& code) {
    ASSERT_TRUE(result) << httplib::to_string(result.error());
    EXPECT_EQ(result->status, status) << result->body;
    EXPECT_EQ(ErrorCode(result->body), code) << result->body;
  };
  // The one slot is held by a gRPC stream that sent only its options.
  {
    ManualStream holder(server->NewChannel());
    v1::GenerateOptions options = FeatureOptions();
    ASSERT_TRUE(holder.SendOptions(options));
    ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 1; }));
    expect(http.Post("/v1/generate", auth, env->audio, "audio/flac"), 429, "RESOURCE_EXHAUSTED");
    holder.Cancel();
  }
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 0; }));

  // The server is draining.
  server->server().context().admission().StartDraining();
  httplib::Result draining = http.Post("/v1/generate", auth, env->audio, "audio/flac");
  expect(draining, 503, "UNAVAILABLE");
  EXPECT_EQ(draining->get_header_value("Retry-After"), "1");
}

// While the model loads every route that needs it is a 503 with Retry-After (UNAVAILABLE:
// retry soon), and the probes say not serving; once it is loaded they answer 200.
TEST(HttpGatewayErrorTest, WhileTheModelLoadsEveryRouteSays503WithRetryAfter) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto gate = std::make_shared<LoadGate>();
  service::ModelBackend backend = env->backend;
  backend.load_model = [inner = env->backend.load_model, gate](const std::string& dir,
                                                               const LoadOptions& options) {
    gate->Wait();
    return inner(dir, options);
  };
  auto server = TestServer::Start(
      *env, [](service::ServerConfig& c) { c.http_address = "127.0.0.1:0"; }, &backend,
      /*wait_for_model=*/false);
  ASSERT_NE(server, nullptr);
  httplib::Client http("127.0.0.1", HttpPort(*server));
  const auto expect_loading = [&](const httplib::Result& result) {
    ASSERT_TRUE(result) << httplib::to_string(result.error());
    EXPECT_EQ(result->status, 503) << result->body;
    EXPECT_EQ(ErrorCode(result->body), "UNAVAILABLE") << result->body;
    EXPECT_NE(result->body.find("retry"), std::string::npos) << result->body;
    EXPECT_EQ(result->get_header_value("Retry-After"), "1");
  };
  expect_loading(http.Get("/v1/model"));
  expect_loading(http.Post("/v1/generate", env->audio, "audio/flac"));
  expect_loading(http.Post("/v1/export?format=bvh", "{\"codes\":{\"up\":[1],\"down\":[1]}}",
                           "application/json"));
  for (const char* probe : {"/healthz", "/readyz"}) {
    httplib::Result result = http.Get(probe);
    ASSERT_TRUE(result);
    EXPECT_EQ(result->status, 503) << probe;
    EXPECT_EQ(result->get_header_value("Retry-After"), "1") << probe;
  }

  gate->Open();
  ASSERT_TRUE(server->server().WaitForModel(absl::Seconds(60)).ok());
  httplib::Result model = http.Get("/v1/model");
  ASSERT_TRUE(model);
  EXPECT_EQ(model->status, 200) << model->body;
  for (const char* probe : {"/healthz", "/readyz"}) {
    httplib::Result result = http.Get(probe);
    ASSERT_TRUE(result);
    EXPECT_EQ(result->status, 200) << probe;
    EXPECT_EQ(result->body, "ok\n") << probe;
    EXPECT_FALSE(result->has_header("Retry-After")) << probe;
  }
}

// A client that goes away mid-stream cancels its generation: the slot is free long before the
// dance would have ended.
TEST(HttpGatewayDisconnectTest, ADisconnectFreesTheSlot) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  FakeDanceModel::Options slow;
  slow.step_delay = std::chrono::milliseconds(10);  // 2000 steps: 20 s if nobody cancels
  const service::ModelBackend backend = FakeBackend(std::make_shared<FakeDanceModel>(slow));
  auto server = StartWithGateway(*env, {}, &backend);
  std::string long_audio(64 * 2000, 'x');
  for (size_t i = 0; i < long_audio.size(); ++i) long_audio[i] = static_cast<char>('a' + i % 23);

  httplib::Client http("127.0.0.1", HttpPort(*server));
  httplib::Request request;
  request.method = "POST";
  request.path = "/v1/generate?latency_mode=LATENCY_MODE_LOW";
  request.body = long_audio;
  request.set_header("Content-Type", "audio/flac");
  std::string received;
  request.content_receiver = [&](const char* data, size_t length, uint64_t, uint64_t) {
    received.append(data, length);
    // Hang up once the first motion chunk is here.
    return received.find("\"motion\"") == std::string::npos;
  };
  const auto start = std::chrono::steady_clock::now();
  httplib::Result result = http.send(request);
  EXPECT_FALSE(result);  // the client cancelled the read
  EXPECT_NE(received.find("\"header\""), std::string::npos);
  ASSERT_TRUE(server->server().context().admission().active() == 1 ||
              server->server().context().metrics().cancellations.value() > 0);
  ASSERT_TRUE(WaitUntil([&] { return server->server().context().admission().active() == 0; },
                        std::chrono::milliseconds(10000)));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(12));
  EXPECT_EQ(server->server().context().metrics().cancellations.value(), 1u);
  EXPECT_EQ(server->server().context().metrics().streams_finished.Snapshot()["ok"], 0);
}

TEST(HttpGatewayCorsTest, CorsHeadersOnlyForTheConfiguredOrigin) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  {
    auto server = StartWithGateway(*env);
    httplib::Client http("127.0.0.1", HttpPort(*server));
    httplib::Result model = http.Get("/v1/model");
    ASSERT_TRUE(model);
    EXPECT_FALSE(model->has_header("Access-Control-Allow-Origin"));
    httplib::Result preflight = http.Options("/v1/generate");
    ASSERT_TRUE(preflight);
    EXPECT_NE(preflight->status, 204);
  }
  auto server = StartWithGateway(
      *env, [](service::ServerConfig& c) { c.http_cors_origin = "https://dance.example"; });
  httplib::Client http("127.0.0.1", HttpPort(*server));
  httplib::Result model = http.Get("/v1/model");
  ASSERT_TRUE(model);
  EXPECT_EQ(model->get_header_value("Access-Control-Allow-Origin"), "https://dance.example");
  httplib::Result preflight = http.Options("/v1/generate");
  ASSERT_TRUE(preflight);
  EXPECT_EQ(preflight->status, 204);
  EXPECT_NE(preflight->get_header_value("Access-Control-Allow-Headers").find("Authorization"),
            std::string::npos);
}

TEST(HttpGatewayPageTest, ServesTheWebRootAndNothingOutsideIt) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  TempDir dir("web-root");
  ASSERT_TRUE(WriteFileAtomically(dir.File("index.html"), "<!doctype html><p>hi</p>").ok());
  ASSERT_TRUE(WriteFileAtomically(dir.File("app.js"), "export {};").ok());
  auto server = StartWithGateway(*env, [&](service::ServerConfig& c) { c.web_root = dir.path(); });
  ASSERT_TRUE(server->server().http_gateway()->serves_page());
  httplib::Client http("127.0.0.1", HttpPort(*server));
  httplib::Result index = http.Get("/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->status, 200);
  EXPECT_EQ(index->body, "<!doctype html><p>hi</p>");
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html");
  EXPECT_EQ(index->get_header_value("X-Content-Type-Options"), "nosniff");
  httplib::Result script = http.Get("/app.js");
  ASSERT_TRUE(script);
  EXPECT_EQ(script->status, 200);
  EXPECT_NE(script->get_header_value("Content-Type").find("javascript"), std::string::npos);
  httplib::Result outside = http.Get("/../tokens");
  ASSERT_TRUE(outside);
  EXPECT_EQ(outside->status, 404);

  // A web_root that is not there is a start-up error, not a server without its page.
  service::ServerConfig config;
  config.model_dir = "(fake)";
  config.listen_address = "127.0.0.1:0";
  config.metrics_address = "";
  config.http_address = "127.0.0.1:0";
  config.web_root = dir.File("missing");
  absl::StatusOr<std::unique_ptr<service::DanceServer>> bad =
      service::DanceServer::Start(config, env->backend);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("web_root"), std::string::npos);
}

// A plain TCP connection to the gateway (for what httplib's client does not do).
int ConnectTo(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  return fd;
}

std::string ReadAll(int fd) {
  std::string text;
  char buffer[4096];
  ssize_t n;
  while ((n = ::recv(fd, buffer, sizeof buffer, 0)) > 0)
    text.append(buffer, static_cast<size_t>(n));
  return text;
}

// The gateway's own connection handling (service/http/gateway_connections.cc): keep-alive past its
// request limit, a request head that comes in pieces, the live path without an upgrade, and a
// connection that never sends a request does not hold up the shutdown.
TEST(HttpGatewayConnectionTest, KeepAliveHeadsInPiecesThePlainLivePathAndAPromptStop) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = StartWithGateway(*env);
  const int port = HttpPort(*server);
  httplib::Client http("127.0.0.1", port);
  http.set_keep_alive(true);
  for (int i = 0; i < 7; ++i) {  // more than the 5 requests a connection serves
    httplib::Result probe = http.Get("/healthz");
    ASSERT_TRUE(probe) << "request " << i;
    EXPECT_EQ(probe->status, 200);
  }

  const int pieces = ConnectTo(port);
  const std::string head = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  ASSERT_EQ(::send(pieces, head.data(), 9, 0), 9);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(::send(pieces, head.data() + 9, head.size() - 9, 0),
            static_cast<ssize_t>(head.size() - 9));
  const std::string answer = ReadAll(pieces);
  ::close(pieces);
  EXPECT_EQ(answer.rfind("HTTP/1.1 200", 0), 0u) << answer.substr(0, 200);

  httplib::Result live = http.Get("/v1/live");
  ASSERT_TRUE(live);
  EXPECT_EQ(live->status, 426);
  EXPECT_EQ(live->get_header_value("Upgrade"), "websocket");
  EXPECT_EQ(ErrorCode(live->body), "INVALID_ARGUMENT");

  const int idle = ConnectTo(port);  // never sends a request (the read timeout is 30 s)
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto start = std::chrono::steady_clock::now();
  server.reset();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ::close(idle);
  EXPECT_LT(seconds, 5.0) << "the shutdown waited for an idle connection";
}

// With the gRPC port's TLS files the gateway speaks HTTPS, with the same certificate.
TEST(HttpGatewayTlsTest, TheGatewaySpeaksTlsWithTheServersCertificate) {
  std::shared_ptr<ServiceTestEnv> env = MakeFakeEnv();
  auto server = StartWithGateway(*env, [](service::ServerConfig& c) {
    c.tls_cert_file = TestDataPath("tls/server.pem");
    c.tls_key_file = TestDataPath("tls/server.key");
  });
  ASSERT_NE(server, nullptr);
  httplib::SSLClient https("localhost", HttpPort(*server));
  https.set_ca_cert_path(TestDataPath("tls/ca.pem").c_str());
  https.enable_server_certificate_verification(true);
  httplib::Result model = https.Get("/v1/model");
  ASSERT_TRUE(model) << httplib::to_string(model.error());
  EXPECT_EQ(model->status, 200);
  httplib::Client plain("127.0.0.1", HttpPort(*server));
  plain.set_read_timeout(5, 0);
  httplib::Result refused = plain.Get("/v1/model");
  EXPECT_TRUE(!refused || refused->status != 200);
}

}  // namespace
}  // namespace bailando::testing
