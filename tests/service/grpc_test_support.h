// Helpers for the in-process gRPC tests: a server on 127.0.0.1:0, a hand-driven Generate stream,
// the model environments the tests run against (the facade TEST DOUBLE, and the real reference
// model of tests/data/bailando-tiny), reflection and comparison helpers.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "bailando/v1/dance.grpc.pb.h"
#include "client/dance_client.h"
#include "core/generation/dance_model.h"
#include "service/model_backend.h"
#include "service/server.h"

namespace bailando::testing {

// What a test suite runs against. The reference model has the same weights as the served one
// and gives the offline results.
struct ServiceTestEnv {
  std::string name;
  service::ModelBackend backend;
  std::string model_dir;
  std::shared_ptr<DanceModel> reference;
  std::string audio;  // the bytes of an audio file the front end reads
  // Joints may differ from the offline decode by this fraction of the offline max |value|.
  double joint_relative_tolerance = 1e-4;
};

// The facade TEST DOUBLE (fake_dance_model.h), with a small step delay to make batching visible.
std::shared_ptr<ServiceTestEnv> MakeFakeEnv();
// The reference model (tests/data/bailando-tiny) converted into a temporary folder (once per
// process), the real facade backend, and the reference WAV clip. Fails the test on errors.
std::shared_ptr<ServiceTestEnv> MakeTinyModelEnv();

class TestServer {
 public:
  // Listens on 127.0.0.1:0 (metrics too) and, unless wait_for_model is false, waits until the
  // model is loaded.
  static std::unique_ptr<TestServer> Start(
      const ServiceTestEnv& env, const std::function<void(service::ServerConfig&)>& tweak = {},
      const service::ModelBackend* backend = nullptr, bool wait_for_model = true);
  service::DanceServer& server() { return *server_; }
  const std::string& address() const { return address_; }
  client::DanceClient& client() { return *client_; }
  v1::DanceService::Stub& stub() { return *stub_; }
  // A separate connection (its own HTTP/2 flow control), optionally without BDP probing so that
  // its receive window stays small (slow-reader tests).
  std::shared_ptr<grpc::Channel> NewChannel(bool small_receive_window = false) const;

 private:
  std::unique_ptr<service::DanceServer> server_;
  std::string address_;
  std::unique_ptr<client::DanceClient> client_;
  std::unique_ptr<v1::DanceService::Stub> stub_;
};

// A Generate call driven by hand: messages are sent when the test says, the response side is
// read by a background thread (started at once, or later for a slow reader).
class ManualStream {
 public:
  explicit ManualStream(std::shared_ptr<grpc::Channel> channel,
                        absl::Duration deadline = absl::InfiniteDuration(),
                        bool start_reading = true);
  ~ManualStream();

  bool Send(const v1::GenerateRequest& request);
  bool SendOptions(const v1::GenerateOptions& options);
  // Frames (n, 438) in messages of `per_message` frames.
  bool SendFeatures(const std::vector<float>& frames, int per_message = 8);
  bool SendAudio(const std::string& bytes, size_t chunk = 32 << 10);
  void CloseInput();  // half-close
  void StartReading();
  void Cancel() { context_.TryCancel(); }
  // Waits for `n` motion chunks, or the end of the stream.
  bool WaitForMotion(size_t n,
                     std::chrono::milliseconds timeout = std::chrono::milliseconds(30000));
  bool WaitForEnd(std::chrono::milliseconds timeout = std::chrono::milliseconds(60000));
  grpc::Status Finish();  // waits for the end of the responses, returns the status
  std::vector<v1::GenerateResponse> responses();
  client::GenerationResult result();  // concatenated motion + header + summary

 private:
  grpc::ClientContext context_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::DanceService::Stub> stub_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GenerateRequest, v1::GenerateResponse>> stream_;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<v1::GenerateResponse> responses_;
  bool reads_done_ = false;
  bool finished_ = false;
  grpc::Status status_;
};

// Runs a whole Generate call from a list of messages (half-closing after them).
grpc::Status RunGenerate(v1::DanceService::Stub& stub,
                         const std::vector<v1::GenerateRequest>& messages,
                         std::vector<v1::GenerateResponse>* responses = nullptr);

v1::GenerateRequest OptionsMessage(const v1::GenerateOptions& options);
v1::GenerateRequest FeaturesMessage(const std::vector<float>& values);
v1::GenerateRequest AudioMessage(const std::string& bytes);
v1::GenerateOptions FeatureOptions();
v1::GenerateOptions AudioOptions();

// Reflection (grpc.reflection.v1alpha, as grpcurl uses it): the listed service names, and the
// names of the files in the descriptor set containing `symbol`.
absl::StatusOr<std::vector<std::string>> ReflectionListServices(
    const std::shared_ptr<grpc::Channel>& channel);
absl::StatusOr<std::vector<std::string>> ReflectionFileContainingSymbol(
    const std::shared_ptr<grpc::Channel>& channel, const std::string& symbol);

// GET http://127.0.0.1:port/path -> (status code, body).
std::pair<int, std::string> HttpGet(int port, const std::string& path);

// Offline reference for a stream's input.
struct OfflineResult {
  DanceCodes codes;
  std::vector<float> joints;
};
OfflineResult Offline(const ServiceTestEnv& env, const std::vector<float>& music,
                      const SessionOptions& options = {});
std::vector<float> AudioFeaturesOf(const ServiceTestEnv& env, const std::string& audio);
// The music beats the backend tracks for that audio (what a stream's summary reports).
MusicBeats AudioMusicBeatsOf(const ServiceTestEnv& env, const std::string& audio);

// max |a - b| <= tolerance * max(1, max |b|), with a readable failure.
::testing::AssertionResult JointsNear(const std::vector<float>& actual,
                                      const std::vector<float>& expected,
                                      double relative_tolerance);

bool WaitUntil(const std::function<bool()>& condition,
               std::chrono::milliseconds timeout = std::chrono::milliseconds(20000));

}  // namespace bailando::testing
