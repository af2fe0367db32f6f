// Client library for the bailando.v1 DanceService: stream music (audio file bytes or 438-d
// feature frames) and receive the dance while it is generated, either message by message
// (GenerateStream::Read, an iterator) or through callbacks (DanceClient::Generate).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "bailando/v1/dance.grpc.pb.h"
#include "core/common/constants.h"

namespace bailando::client {

// gRPC status -> absl::Status with the same code and the server's message.
absl::Status FromGrpcStatus(const grpc::Status& status);

// The music of one request.
struct MusicInput {
  enum class Kind { kAudio, kFeatures };
  Kind kind = Kind::kFeatures;
  std::string audio;            // the bytes of one audio file (kAudio)
  std::vector<float> features;  // (frames, 438) row-major (kFeatures)

  static MusicInput Audio(std::string bytes);
  static MusicInput Features(std::vector<float> frames);
  int64_t num_frames() const { return static_cast<int64_t>(features.size() / kMusicFeatureDim); }
};

// How the input is sent.
struct SendOptions {
  size_t audio_chunk_bytes = 64 << 10;
  int frames_per_message = 8;  // feature frames per message
  // > 0: send feature frames at this rate (7.5 = as a live source would); 0 = as fast as possible.
  double pace_fps = 0;
  // Feature input: declare the frame count in the options (the header then knows the length).
  bool declare_frame_count = true;
};

struct CallOptions {
  absl::Duration deadline = absl::InfiniteDuration();  // from the call's start
  // Sent as `authorization: Bearer <token>` when not empty (servers with --auth_tokens_file).
  std::string bearer_token;
};

// How the channel is secured. Plaintext by default; with `tls`, the server's certificate is
// checked against `ca_file` (PEM; empty = the system's roots), and `cert_file` + `key_file`
// present a client certificate (mTLS).
struct ChannelSecurity {
  bool tls = false;
  std::string ca_file;
  std::string cert_file;
  std::string key_file;
};

// One running Generate / GenerateFromAudio call. Read() until it returns false, then Finish().
// Input is sent by a background thread, so reading never waits for sending.
class GenerateStream {
 public:
  ~GenerateStream();  // cancels the call if it has not been finished
  GenerateStream(const GenerateStream&) = delete;
  GenerateStream& operator=(const GenerateStream&) = delete;

  // Blocks for the next message; false once the server has sent everything (or the call broke).
  bool Read(v1::GenerateResponse* response);
  // Cancels the call (any thread); Read() then returns false and Finish() CANCELLED.
  void Cancel();
  // The call's final status (server's code and message). Cancels first if Read() has not
  // reached the end.
  absl::Status Finish();

 private:
  friend class DanceClient;
  GenerateStream() = default;
  void SendInput(v1::GenerateOptions options, MusicInput input, SendOptions send);

  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GenerateRequest, v1::GenerateResponse>> bidi_;
  std::unique_ptr<grpc::ClientReader<v1::GenerateResponse>> reader_;
  std::thread sender_;
  std::mutex mu_;
  std::condition_variable cancel_cv_;  // wakes a pacing sender
  bool cancelled_ = false;
  bool reads_done_ = false;
  bool finished_ = false;
  absl::Status status_;
};

// Everything a finished generation returned.
struct GenerationResult {
  v1::StreamHeader header;
  std::vector<float> joints;  // (frames, 24, 3) world positions, metres
  std::vector<int64_t> codes_up, codes_down;
  // With OutputOptions.rotations: (frames, 24, 4) x, y, z, w and (frames, 3), on
  // header.skeleton.
  std::vector<float> local_rotations, root_positions;
  v1::GenerationSummary summary;
  int64_t frames() const { return static_cast<int64_t>(joints.size() / (kNumJoints * 3)); }
};

struct GenerateCallbacks {
  std::function<void(const v1::StreamHeader&)> on_header;
  std::function<void(const v1::MotionChunk&)> on_motion;
  std::function<void(const v1::GenerationSummary&)> on_summary;
};

class DanceClient {
 public:
  // An insecure channel to "host:port" that accepts large messages (feature responses).
  static std::unique_ptr<DanceClient> Connect(const std::string& address);
  // The same, secured as `security` says; INVALID_ARGUMENT / NOT_FOUND naming an unreadable file.
  static absl::StatusOr<std::unique_ptr<DanceClient>> Connect(const std::string& address,
                                                              const ChannelSecurity& security);
  explicit DanceClient(std::shared_ptr<grpc::Channel> channel);

  // Generate (bidirectional): sends `options` (input kind set from `input`), then the input, then
  // half-closes.
  std::unique_ptr<GenerateStream> StartGenerate(v1::GenerateOptions options, MusicInput input,
                                                const SendOptions& send = {},
                                                const CallOptions& call = {});
  // GenerateFromAudio: the whole file in one request.
  std::unique_ptr<GenerateStream> StartGenerateFromAudio(v1::GenerateOptions options,
                                                         std::string audio,
                                                         const CallOptions& call = {});

  // Runs a stream to its end, calling back per message (on the calling thread). Checks the
  // protocol (header first, contiguous chunks, summary last): a violation is INTERNAL.
  absl::Status Consume(GenerateStream& stream, const GenerateCallbacks& callbacks);
  // Consume() collecting everything.
  absl::StatusOr<GenerationResult> Collect(GenerateStream& stream);

  absl::StatusOr<v1::GetModelInfoResponse> GetModelInfo(const CallOptions& call = {});
  absl::StatusOr<v1::ExtractFeaturesResponse> ExtractFeatures(std::string audio,
                                                              v1::FeatureProfile profile,
                                                              const CallOptions& call = {});
  // ExportDance: the dance (request.joints or request.codes_*) as a .bvh or .glb file.
  absl::StatusOr<v1::ExportDanceResponse> ExportDance(const v1::ExportDanceRequest& request,
                                                      const CallOptions& call = {});
  // grpc.health.v1 Check of `service` ("" = the server as a whole): true iff SERVING.
  absl::StatusOr<bool> CheckHealth(const std::string& service = "", const CallOptions& call = {});

  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::DanceService::Stub> stub_;
};

}  // namespace bailando::client
