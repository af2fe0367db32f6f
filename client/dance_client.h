// Client library for the bailando.v1 DanceService: stream music (audio file bytes, 438-d feature
// frames, or raw PCM from a live source) and receive the dance while it is generated, either
// message by message (GenerateStream::Read, an iterator) or through callbacks
// (DanceClient::Consume). Live (PCM) streams also report each frame's latency.
#pragma once

#include <atomic>
#include <chrono>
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
#include "client/live_latency.h"
#include "client/pcm_source.h"
#include "core/common/constants.h"

namespace bailando::client {

// gRPC status -> absl::Status with the same code and the server's message.
absl::Status FromGrpcStatus(const grpc::Status& status);

// The music of one request.
struct MusicInput {
  enum class Kind { kAudio, kFeatures, kPcm };
  Kind kind = Kind::kFeatures;
  std::string audio;            // the bytes of one audio file (kAudio)
  std::vector<float> features;  // (frames, 438) row-major (kFeatures)
  // kPcm (INPUT_KIND_PCM, a live stream): the samples' layout, and exactly one of: mono samples
  // in memory (sent as f32le, one channel), raw bytes in memory, or a source read as it arrives.
  v1::PcmFormat pcm_format;
  std::vector<float> pcm_samples;
  std::string pcm_bytes;
  std::shared_ptr<PcmByteSource> pcm_source;

  static MusicInput Audio(std::string bytes);
  static MusicInput Features(std::vector<float> frames);
  // Mono float samples in [-1, 1] at `sample_rate_hz` (e.g. a file decoded by DecodeAudioFile).
  static MusicInput PcmSamples(std::vector<float> mono, int sample_rate_hz);
  // Raw interleaved samples as `format` says.
  static MusicInput PcmBytes(std::string bytes, const v1::PcmFormat& format);
  // Raw interleaved samples read from `source` while the stream runs, until it ends.
  static MusicInput PcmStream(std::shared_ptr<PcmByteSource> source, const v1::PcmFormat& format);
  int64_t num_frames() const { return static_cast<int64_t>(features.size() / kMusicFeatureDim); }
};

// Bytes per sample frame (all channels) of `format`; 0 when its encoding is unset.
int PcmBytesPerFrame(const v1::PcmFormat& format);

// How the input is sent.
struct SendOptions {
  size_t audio_chunk_bytes = 64 << 10;
  int frames_per_message = 8;  // feature frames per message
  // > 0: send feature frames at this rate (7.5 = as a live source would); 0 = as fast as possible.
  double pace_fps = 0;
  // Feature input: declare the frame count in the options (the header then knows the length).
  bool declare_frame_count = true;
  // PCM input: the pace in multiples of real time (1 = as the music plays, k = k times faster,
  // 0 = as fast as possible), in chunks of about `pcm_chunk_seconds` of music. A chunk is sent
  // once its last sample exists at that pace (a source read as it arrives is also sent no
  // earlier than it arrives).
  double pcm_pace = 1.0;
  double pcm_chunk_seconds = 0.02;
  // PCM input: when set and true, the input ends at the next chunk (half-close), as if the
  // source had ended: the server then flushes the dance and sends the summary (Ctrl-C in the CLI).
  const std::atomic<bool>* stop_input = nullptr;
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

  // PCM input: the latency of every motion frame read so far, in order: its arrival (when Read()
  // returned its chunk) minus the sending of the sample at its music time (PcmSendLog). Empty for
  // other inputs. For the thread that calls Read().
  const std::vector<double>& frame_latency_seconds() const { return frame_latencies_; }
  // PCM input: when each sample was sent (null for other inputs).
  const PcmSendLog* pcm_send_log() const { return pcm_log_.get(); }
  // A failure of the input side (reading the PCM source): the call was cancelled because of it,
  // and Finish() returns this status.
  absl::Status send_error() const;

 private:
  friend class DanceClient;
  GenerateStream() = default;
  void SendInput(v1::GenerateOptions options, MusicInput input, SendOptions send);
  // Sends PCM chunks at the pace; false when the call ended (or was cancelled) meanwhile.
  bool SendPcm(MusicInput& input, const SendOptions& send);
  // Waits until `due`; false when cancelled meanwhile. Wakes early to look at `stop`.
  bool WaitUntil(std::chrono::steady_clock::time_point due, const std::atomic<bool>* stop);

  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GenerateRequest, v1::GenerateResponse>> bidi_;
  std::unique_ptr<grpc::ClientReader<v1::GenerateResponse>> reader_;
  std::thread sender_;
  mutable std::mutex mu_;
  std::condition_variable cancel_cv_;  // wakes a pacing sender
  bool cancelled_ = false;
  bool reads_done_ = false;
  bool finished_ = false;
  absl::Status status_;
  absl::Status send_error_;              // guarded by mu_
  std::shared_ptr<PcmSendLog> pcm_log_;  // PCM input
  std::vector<double> frame_latencies_;  // PCM input, filled by Read()
};

// Everything a finished generation returned.
struct GenerationResult {
  v1::StreamHeader header;
  std::vector<float> joints;  // (frames, 24, 3) world positions, metres
  std::vector<int64_t> codes_up, codes_down;
  // With OutputOptions.rotations: (frames, 24, 4) x, y, z, w and (frames, 3), on
  // header.skeleton.
  std::vector<float> local_rotations, root_positions;
  // With OutputOptions.foot_contacts: (frames, 4) 0 / 1, left ankle, right ankle, left toe,
  // right toe.
  std::vector<int32_t> foot_contacts;
  v1::GenerationSummary summary;
  // PCM input: one latency per frame, seconds (GenerateStream::frame_latency_seconds).
  std::vector<double> frame_latency_seconds;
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

  // Generate (bidirectional): sends `options` (input kind set from `input`; for PCM also
  // options.pcm from the input's format), then the input, then half-closes.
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
  // Of one served model: `model` as GenerateOptions.model ("name" or "name:version").
  absl::StatusOr<v1::GetModelInfoResponse> GetModelInfo(const std::string& model,
                                                        const CallOptions& call = {});
  // The server's models and their versions (states, failure reasons).
  absl::StatusOr<v1::ListModelsResponse> ListModels(const CallOptions& call = {});
  absl::StatusOr<v1::ExtractFeaturesResponse> ExtractFeatures(std::string audio,
                                                              v1::FeatureProfile profile,
                                                              const CallOptions& call = {});
  // ExportDance: the dance (request.joints or request.codes) as a .bvh or .glb file.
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
