// In-process gRPC test helpers.
#include "tests/service/grpc_test_support.h"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <grpcpp/generic/generic_stub.h>

#include "absl/strings/str_cat.h"
#include "service/facade_backend.h"
#include "tests/model/test_models.h"
#include "tests/service/fake_dance_model.h"
#include "tests/support/test_data.h"

// After the project's headers: httplib's <resolv.h> defines the macro _res, a parameter name in
// Eigen's headers (which the motion layer's rest skeleton includes).
#include <httplib.h>  // NOLINT(build/include_order)

namespace bailando::testing {

std::shared_ptr<ServiceTestEnv> MakeFakeEnv() {
  auto env = std::make_shared<ServiceTestEnv>();
  env->name = "fake";
  FakeDanceModel::Options options;
  options.step_delay = std::chrono::microseconds(300);
  auto model = std::make_shared<FakeDanceModel>(options);
  env->backend = FakeBackend(model);
  env->model_dir = "(fake)";
  env->reference = model;
  // Any bytes the fake front end accepts: 64 bytes per music frame.
  env->audio.resize(64 * 40);
  for (size_t i = 0; i < env->audio.size(); ++i)
    env->audio[i] = static_cast<char>('a' + (i * 7) % 26);
  env->joint_relative_tolerance = 0;  // the fake decoder is exact
  return env;
}

std::shared_ptr<ServiceTestEnv> MakeTinyModelEnv() {
  static std::shared_ptr<ServiceTestEnv> cached;
  static bool tried = false;
  if (tried) {
    if (cached == nullptr) ADD_FAILURE() << "the tiny model environment failed to set up earlier";
    return cached;
  }
  tried = true;
  const std::string model_dir = ConvertedReferenceModel();
  if (model_dir.empty()) return nullptr;  // the conversion failed the test already
  auto env = std::make_shared<ServiceTestEnv>();
  env->name = "tiny";
  env->backend = service::FacadeBackend();
  env->model_dir = model_dir;
  absl::StatusOr<std::shared_ptr<DanceModel>> reference = DanceModel::Load(model_dir);
  if (!reference.ok()) {
    ADD_FAILURE() << "loading the converted tiny model failed: " << reference.status();
    return nullptr;
  }
  env->reference = *reference;
  absl::StatusOr<std::string> audio = ReadTestFile("audio/clicks_sparse_3840.wav");
  if (!audio.ok()) {
    ADD_FAILURE() << audio.status();
    return nullptr;
  }
  env->audio = *std::move(audio);
  env->joint_relative_tolerance = 1e-4;  // the reference data's own agreement bound for poses
  cached = env;
  return env;
}

// ---- TestServer -----------------------------------------------------------------------------

std::unique_ptr<TestServer> TestServer::Start(
    const ServiceTestEnv& env, const std::function<void(service::ServerConfig&)>& tweak,
    const service::ModelBackend* backend, bool wait_for_model) {
  service::ServerConfig config;
  config.listen_address = "127.0.0.1:0";
  config.metrics_address = "127.0.0.1:0";
  config.model_dir = env.model_dir;
  config.drain_timeout = absl::Seconds(10);
  if (tweak) tweak(config);
  absl::StatusOr<std::unique_ptr<service::DanceServer>> server =
      service::DanceServer::Start(config, backend != nullptr ? *backend : env.backend);
  if (!server.ok()) {
    ADD_FAILURE() << "server start failed: " << server.status();
    return nullptr;
  }
  auto test_server = std::unique_ptr<TestServer>(new TestServer());
  test_server->server_ = *std::move(server);
  test_server->address_ = absl::StrCat("127.0.0.1:", test_server->server_->port());
  if (wait_for_model) {
    absl::Status loaded = test_server->server_->WaitForModel(absl::Seconds(120));
    if (!loaded.ok()) {
      ADD_FAILURE() << "model load failed: " << loaded;
      return nullptr;
    }
  }
  test_server->client_ = client::DanceClient::Connect(test_server->address_);
  test_server->stub_ = v1::DanceService::NewStub(test_server->client_->channel());
  return test_server;
}

std::shared_ptr<grpc::Channel> TestServer::NewChannel(bool small_receive_window) const {
  grpc::ChannelArguments arguments;
  arguments.SetMaxReceiveMessageSize(-1);
  // A distinct channel argument keeps gRPC from sharing the subchannel (and its connection).
  static std::atomic<int> next_channel{0};
  arguments.SetInt("bailando.test.unique_channel", next_channel++);
  if (small_receive_window) arguments.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  return grpc::CreateCustomChannel(address_, grpc::InsecureChannelCredentials(), arguments);
}

// ---- ManualStream ---------------------------------------------------------------------------

ManualStream::ManualStream(std::shared_ptr<grpc::Channel> channel, absl::Duration deadline,
                           bool start_reading)
    : channel_(std::move(channel)), stub_(v1::DanceService::NewStub(channel_)) {
  if (deadline < absl::Hours(24 * 365)) {
    context_.set_deadline(std::chrono::system_clock::now() +
                          std::chrono::duration_cast<std::chrono::system_clock::duration>(
                              absl::ToChronoNanoseconds(deadline)));
  }
  stream_ = stub_->Generate(&context_);
  if (start_reading) StartReading();
}

ManualStream::~ManualStream() {
  if (!finished_) {
    context_.TryCancel();
    Finish();
  }
}

void ManualStream::StartReading() {
  if (reader_.joinable()) return;
  reader_ = std::thread([this] {
    v1::GenerateResponse response;
    while (stream_->Read(&response)) {
      std::lock_guard<std::mutex> lock(mu_);
      responses_.push_back(response);
      cv_.notify_all();
    }
    std::lock_guard<std::mutex> lock(mu_);
    reads_done_ = true;
    cv_.notify_all();
  });
}

bool ManualStream::Send(const v1::GenerateRequest& request) { return stream_->Write(request); }

bool ManualStream::SendOptions(const v1::GenerateOptions& options) {
  return Send(OptionsMessage(options));
}

bool ManualStream::SendFeatures(const std::vector<float>& frames, int per_message) {
  const size_t step = static_cast<size_t>(per_message) * kMusicFeatureDim;
  for (size_t offset = 0; offset < frames.size(); offset += step) {
    const size_t end = std::min(frames.size(), offset + step);
    if (!Send(FeaturesMessage(std::vector<float>(frames.begin() + offset, frames.begin() + end))))
      return false;
  }
  return true;
}

bool ManualStream::SendAudio(const std::string& bytes, size_t chunk) {
  for (size_t offset = 0; offset < bytes.size(); offset += chunk) {
    if (!Send(AudioMessage(bytes.substr(offset, chunk)))) return false;
  }
  return true;
}

void ManualStream::CloseInput() { stream_->WritesDone(); }

bool ManualStream::WaitForMotion(size_t n, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] {
    size_t motion = 0;
    for (const auto& r : responses_) motion += r.has_motion() ? 1 : 0;
    return reads_done_ || motion >= n;
  });
}

bool ManualStream::WaitForEnd(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] { return reads_done_; });
}

grpc::Status ManualStream::Finish() {
  if (finished_) return status_;
  StartReading();
  reader_.join();
  status_ = stream_->Finish();
  finished_ = true;
  return status_;
}

std::vector<v1::GenerateResponse> ManualStream::responses() {
  std::lock_guard<std::mutex> lock(mu_);
  return responses_;
}

client::GenerationResult ManualStream::result() {
  client::GenerationResult result;
  for (const auto& r : responses()) {
    if (r.has_header()) result.header = r.header();
    if (r.has_summary()) result.summary = r.summary();
    if (!r.has_motion()) continue;
    result.joints.insert(result.joints.end(), r.motion().joints().begin(),
                         r.motion().joints().end());
    result.codes_up.insert(result.codes_up.end(), r.motion().codes_up().begin(),
                           r.motion().codes_up().end());
    result.codes_down.insert(result.codes_down.end(), r.motion().codes_down().begin(),
                             r.motion().codes_down().end());
  }
  return result;
}

grpc::Status RunGenerate(v1::DanceService::Stub& stub,
                         const std::vector<v1::GenerateRequest>& messages,
                         std::vector<v1::GenerateResponse>* responses) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto stream = stub.Generate(&context);
  for (const auto& m : messages) {
    if (!stream->Write(m)) break;
  }
  stream->WritesDone();
  v1::GenerateResponse response;
  while (stream->Read(&response)) {
    if (responses != nullptr) responses->push_back(response);
  }
  return stream->Finish();
}

v1::GenerateRequest OptionsMessage(const v1::GenerateOptions& options) {
  v1::GenerateRequest request;
  *request.mutable_options() = options;
  return request;
}

v1::GenerateRequest FeaturesMessage(const std::vector<float>& values) {
  v1::GenerateRequest request;
  request.mutable_features()->mutable_values()->Add(values.begin(), values.end());
  return request;
}

v1::GenerateRequest AudioMessage(const std::string& bytes) {
  v1::GenerateRequest request;
  request.mutable_audio()->set_data(bytes);
  return request;
}

v1::GenerateOptions FeatureOptions() {
  v1::GenerateOptions options;
  options.set_input(v1::INPUT_KIND_FEATURES);
  return options;
}

v1::GenerateOptions AudioOptions() {
  v1::GenerateOptions options;
  options.set_input(v1::INPUT_KIND_AUDIO);
  return options;
}

// ---- reflection -----------------------------------------------------------------------------

namespace {

namespace pb = google::protobuf;

// One request/response exchange on ServerReflectionInfo, with messages built from the
// descriptors libgrpc++_reflection registers (its headers are not installed).
absl::StatusOr<std::unique_ptr<pb::Message>> ReflectionExchange(
    const std::shared_ptr<grpc::Channel>& channel, const std::string& request_field,
    const std::string& value) {
  const pb::DescriptorPool* pool = pb::DescriptorPool::generated_pool();
  const pb::Descriptor* request_type =
      pool->FindMessageTypeByName("grpc.reflection.v1alpha.ServerReflectionRequest");
  const pb::Descriptor* response_type =
      pool->FindMessageTypeByName("grpc.reflection.v1alpha.ServerReflectionResponse");
  if (request_type == nullptr || response_type == nullptr) {
    return absl::InternalError("reflection message types are not linked in");
  }
  std::unique_ptr<pb::Message> request(
      pb::MessageFactory::generated_factory()->GetPrototype(request_type)->New());
  request->GetReflection()->SetString(request.get(), request_type->FindFieldByName(request_field),
                                      value);
  std::string serialized;
  request->SerializeToString(&serialized);

  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  grpc::CompletionQueue cq;
  auto call = stub.PrepareCall(
      &context, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  void* tag = nullptr;
  bool ok = false;
  const auto step = [&](intptr_t expected) {
    return cq.Next(&tag, &ok) && ok && reinterpret_cast<intptr_t>(tag) == expected;
  };
  // A step that fails ends the call: the server's status then says why (UNIMPLEMENTED when the
  // server has no reflection service).
  const auto failed = [&](const char* what) -> absl::Status {
    grpc::Status status;
    call->Finish(&status, reinterpret_cast<void*>(9));
    cq.Next(&tag, &ok);
    if (status.ok()) return absl::UnavailableError(absl::StrCat("reflection: ", what));
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
  };
  call->StartCall(reinterpret_cast<void*>(1));
  if (!step(1)) return absl::UnavailableError("reflection: call did not start");
  grpc::Slice slice(serialized);
  grpc::ByteBuffer outgoing(&slice, 1);
  call->Write(outgoing, reinterpret_cast<void*>(2));
  if (!step(2)) return failed("write failed");
  call->WritesDone(reinterpret_cast<void*>(3));
  if (!step(3)) return failed("writes-done failed");
  grpc::ByteBuffer incoming;
  call->Read(&incoming, reinterpret_cast<void*>(4));
  if (!step(4)) return failed("no response");
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  cq.Next(&tag, &ok);
  std::vector<grpc::Slice> slices;
  incoming.Dump(&slices);
  std::string bytes;
  for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  std::unique_ptr<pb::Message> response(
      pb::MessageFactory::generated_factory()->GetPrototype(response_type)->New());
  if (!response->ParseFromString(bytes))
    return absl::InternalError("reflection: unparsable response");
  return response;
}

}  // namespace

absl::StatusOr<std::vector<std::string>> ReflectionListServices(
    const std::shared_ptr<grpc::Channel>& channel) {
  absl::StatusOr<std::unique_ptr<pb::Message>> response =
      ReflectionExchange(channel, "list_services", "*");
  if (!response.ok()) return response.status();
  const pb::Message& r = **response;
  const pb::FieldDescriptor* list_field =
      r.GetDescriptor()->FindFieldByName("list_services_response");
  if (!r.GetReflection()->HasField(r, list_field))
    return absl::InternalError("reflection: no list_services_response");
  const pb::Message& list = r.GetReflection()->GetMessage(r, list_field);
  const pb::FieldDescriptor* service_field = list.GetDescriptor()->FindFieldByName("service");
  std::vector<std::string> names;
  for (int i = 0; i < list.GetReflection()->FieldSize(list, service_field); ++i) {
    const pb::Message& service = list.GetReflection()->GetRepeatedMessage(list, service_field, i);
    names.push_back(service.GetReflection()->GetString(
        service, service.GetDescriptor()->FindFieldByName("name")));
  }
  return names;
}

absl::StatusOr<std::vector<std::string>> ReflectionFileContainingSymbol(
    const std::shared_ptr<grpc::Channel>& channel, const std::string& symbol) {
  absl::StatusOr<std::unique_ptr<pb::Message>> response =
      ReflectionExchange(channel, "file_containing_symbol", symbol);
  if (!response.ok()) return response.status();
  const pb::Message& r = **response;
  const pb::FieldDescriptor* files_field =
      r.GetDescriptor()->FindFieldByName("file_descriptor_response");
  if (!r.GetReflection()->HasField(r, files_field))
    return absl::NotFoundError("reflection: no file_descriptor_response");
  const pb::Message& files = r.GetReflection()->GetMessage(r, files_field);
  const pb::FieldDescriptor* proto_field =
      files.GetDescriptor()->FindFieldByName("file_descriptor_proto");
  std::vector<std::string> names;
  for (int i = 0; i < files.GetReflection()->FieldSize(files, proto_field); ++i) {
    pb::FileDescriptorProto file;
    file.ParseFromString(files.GetReflection()->GetRepeatedString(files, proto_field, i));
    std::string entry = file.name();
    for (const auto& service : file.service()) {
      for (const auto& method : service.method())
        absl::StrAppend(&entry, " ", service.name(), ".", method.name());
    }
    names.push_back(entry);
  }
  return names;
}

std::pair<int, std::string> HttpGet(int port, const std::string& path) {
  httplib::Client http("127.0.0.1", port);
  http.set_connection_timeout(5);
  http.set_read_timeout(5);
  auto response = http.Get(path.c_str());
  if (!response) return {0, ""};
  return {response->status, response->body};
}

// ---- offline references ---------------------------------------------------------------------

OfflineResult Offline(const ServiceTestEnv& env, const std::vector<float>& music,
                      const SessionOptions& options) {
  OfflineResult result;
  absl::StatusOr<DanceCodes> codes = env.reference->Generate(
      music, static_cast<int64_t>(music.size() / kMusicFeatureDim), options);
  EXPECT_TRUE(codes.ok()) << codes.status();
  if (!codes.ok()) return result;
  result.codes = *codes;
  absl::StatusOr<std::vector<float>> joints = env.reference->DecodeJoints(*codes);
  EXPECT_TRUE(joints.ok()) << joints.status();
  if (joints.ok()) result.joints = *joints;
  return result;
}

std::vector<float> AudioFeaturesOf(const ServiceTestEnv& env, const std::string& audio) {
  absl::StatusOr<MusicFeatures> features = env.backend.extract_features(
      absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(audio.data()), audio.size()),
      FeatureProfile::k7_5Fps, AudioLimits{}, ExtractOptions{});
  EXPECT_TRUE(features.ok()) << features.status();
  if (!features.ok()) return {};
  return std::vector<float>(features->features.begin(), features->features.end());
}

MusicBeats AudioMusicBeatsOf(const ServiceTestEnv& env, const std::string& audio) {
  absl::StatusOr<MusicFeatures> features = env.backend.extract_features(
      absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(audio.data()), audio.size()),
      FeatureProfile::k7_5Fps, AudioLimits{},
      ExtractOptions{.music_beats = true, .keep_going = nullptr});
  EXPECT_TRUE(features.ok()) << features.status();
  if (!features.ok()) return {};
  return features->music_beats;
}

::testing::AssertionResult JointsNear(const std::vector<float>& actual,
                                      const std::vector<float>& expected,
                                      double relative_tolerance) {
  if (actual.size() != expected.size()) {
    return ::testing::AssertionFailure()
           << "joint value counts differ: " << actual.size() << " vs " << expected.size();
  }
  double scale = 1.0;
  for (float v : expected) scale = std::max(scale, static_cast<double>(std::fabs(v)));
  double worst = 0;
  size_t worst_index = 0;
  for (size_t i = 0; i < actual.size(); ++i) {
    const double d = std::fabs(static_cast<double>(actual[i]) - expected[i]);
    if (!(d <= worst)) {
      worst = d;
      worst_index = i;
    }
  }
  if (worst <= relative_tolerance * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max |difference| " << worst << " at value " << worst_index << " (frame "
         << worst_index / 72 << ") exceeds " << relative_tolerance << " x " << scale;
}

bool WaitUntil(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

}  // namespace bailando::testing
