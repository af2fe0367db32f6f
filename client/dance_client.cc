// Client library: streaming calls with a background sender, protocol checks, health probe.
#include "client/dance_client.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "proto/bad_request.h"

namespace bailando::client {
namespace {

void ApplyCallOptions(const CallOptions& call, grpc::ClientContext* context) {
  if (!call.bearer_token.empty()) {
    context->AddMetadata("authorization", absl::StrCat("Bearer ", call.bearer_token));
  }
  if (call.deadline < absl::Hours(24 * 365)) {
    context->set_deadline(std::chrono::system_clock::now() +
                          std::chrono::duration_cast<std::chrono::system_clock::duration>(
                              absl::ToChronoNanoseconds(call.deadline)));
  }
}

}  // namespace

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  // The details' google.rpc.BadRequest (a wrong field) comes back as rpc::FieldViolations.
  return rpc::StatusFromGrpc(status.error_code(), status.error_message(), status.error_details());
}

MusicInput MusicInput::Audio(std::string bytes) {
  MusicInput input;
  input.kind = Kind::kAudio;
  input.audio = std::move(bytes);
  return input;
}

MusicInput MusicInput::Features(std::vector<float> frames) {
  MusicInput input;
  input.kind = Kind::kFeatures;
  input.features = std::move(frames);
  return input;
}

MusicInput MusicInput::PcmSamples(std::vector<float> mono, int sample_rate_hz) {
  MusicInput input;
  input.kind = Kind::kPcm;
  input.pcm_format.set_sample_rate_hz(sample_rate_hz);
  input.pcm_format.set_channels(1);
  input.pcm_format.set_encoding(v1::PCM_ENCODING_F32LE);
  input.pcm_samples = std::move(mono);
  return input;
}

MusicInput MusicInput::PcmBytes(std::string bytes, const v1::PcmFormat& format) {
  MusicInput input;
  input.kind = Kind::kPcm;
  input.pcm_format = format;
  input.pcm_bytes = std::move(bytes);
  return input;
}

MusicInput MusicInput::PcmStream(std::shared_ptr<PcmByteSource> source,
                                 const v1::PcmFormat& format) {
  MusicInput input;
  input.kind = Kind::kPcm;
  input.pcm_format = format;
  input.pcm_source = std::move(source);
  return input;
}

int PcmBytesPerFrame(const v1::PcmFormat& format) {
  switch (format.encoding()) {
    case v1::PCM_ENCODING_S16LE:
      return 2 * format.channels();
    case v1::PCM_ENCODING_F32LE:
      return 4 * format.channels();
    default:
      return 0;
  }
}

namespace {

// Appends mono float samples as float32 little-endian bytes.
void AppendF32Le(const float* samples, size_t count, std::string* out) {
  const size_t at = out->size();
  out->resize(at + 4 * count);
  char* p = out->data() + at;
  for (size_t i = 0; i < count; ++i, p += 4) {
    uint32_t bits = 0;
    std::memcpy(&bits, &samples[i], 4);
    p[0] = static_cast<char>(bits & 0xff);
    p[1] = static_cast<char>((bits >> 8) & 0xff);
    p[2] = static_cast<char>((bits >> 16) & 0xff);
    p[3] = static_cast<char>(bits >> 24);
  }
}

}  // namespace

// ---- GenerateStream -------------------------------------------------------------------------

GenerateStream::~GenerateStream() {
  if (!finished_) Finish().IgnoreError();  // an abandoned call: nobody asks for its status
}

bool GenerateStream::Read(v1::GenerateResponse* response) {
  const bool ok = bidi_ ? bidi_->Read(response) : reader_->Read(response);
  if (ok && pcm_log_ != nullptr && response->has_motion()) {
    pcm_log_->AppendFrameLatencies(response->motion().first_frame(),
                                   response->motion().num_frames(), LatencyClock::now(),
                                   &frame_latencies_);
  }
  if (!ok) {
    std::lock_guard<std::mutex> lock(mu_);
    reads_done_ = true;
  }
  return ok;
}

void GenerateStream::Cancel() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    cancelled_ = true;
  }
  cancel_cv_.notify_all();
  context_.TryCancel();
}

absl::Status GenerateStream::send_error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return send_error_;
}

absl::Status GenerateStream::Finish() {
  bool reads_done = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return status_;
    reads_done = reads_done_;
  }
  if (!reads_done) {
    Cancel();
    v1::GenerateResponse discard;
    while (Read(&discard)) {
    }
  }
  if (sender_.joinable()) sender_.join();
  const grpc::Status status = bidi_ ? bidi_->Finish() : reader_->Finish();
  std::lock_guard<std::mutex> lock(mu_);
  finished_ = true;
  // A failed input (the PCM source) cancelled the call: that is the cause to report.
  status_ = send_error_.ok() ? FromGrpcStatus(status) : send_error_;
  return status_;
}

void GenerateStream::SendInput(v1::GenerateOptions options, MusicInput input, SendOptions send) {
  v1::GenerateRequest request;
  *request.mutable_options() = std::move(options);
  if (!bidi_->Write(request)) return;  // the call ended; Finish() reports why
  if (input.kind == MusicInput::Kind::kAudio) {
    const size_t chunk = std::max<size_t>(1, send.audio_chunk_bytes);
    for (size_t offset = 0; offset < input.audio.size(); offset += chunk) {
      request.Clear();
      request.mutable_audio()->set_data(input.audio.substr(offset, chunk));
      if (!bidi_->Write(request)) return;
    }
  } else if (input.kind == MusicInput::Kind::kPcm) {
    if (!SendPcm(input, send)) return;
  } else {
    const int64_t frames = input.num_frames();
    const int64_t per_message = std::max(1, send.frames_per_message);
    const auto start = std::chrono::steady_clock::now();
    for (int64_t first = 0; first < frames; first += per_message) {
      const int64_t count = std::min(per_message, frames - first);
      if (send.pace_fps > 0) {
        // Frame `first + count - 1` exists at (first + count) / fps seconds into the music.
        const auto due =
            start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>((first + count) / send.pace_fps));
        std::unique_lock<std::mutex> lock(mu_);
        cancel_cv_.wait_until(lock, due, [&] { return cancelled_; });
        if (cancelled_) return;
      }
      request.Clear();
      const float* begin = input.features.data() + first * kMusicFeatureDim;
      request.mutable_features()->mutable_values()->Add(begin, begin + count * kMusicFeatureDim);
      if (!bidi_->Write(request)) return;
    }
  }
  bidi_->WritesDone();
}

bool GenerateStream::WaitUntil(std::chrono::steady_clock::time_point due,
                               const std::atomic<bool>* stop) {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    if (cancelled_) return false;
    const auto now = std::chrono::steady_clock::now();
    if (now >= due || (stop != nullptr && stop->load())) return true;
    // Slices of at most 50 ms: `stop` is set by a signal handler, which cannot notify.
    cancel_cv_.wait_until(lock, std::min(due, now + std::chrono::milliseconds(50)));
  }
}

bool GenerateStream::SendPcm(MusicInput& input, const SendOptions& send) {
  const v1::PcmFormat& format = input.pcm_format;
  const int64_t bytes_per_frame = std::max(1, PcmBytesPerFrame(format));
  const int rate = std::max(1, format.sample_rate_hz());
  const int64_t chunk_frames =
      std::max<int64_t>(1, static_cast<int64_t>(rate * std::max(0.0, send.pcm_chunk_seconds)));
  const size_t chunk_bytes = static_cast<size_t>(chunk_frames * bytes_per_frame);
  const double pace = std::max(0.0, send.pcm_pace);
  const auto stopped = [&] { return send.stop_input != nullptr && send.stop_input->load(); };
  const auto start = std::chrono::steady_clock::now();
  int64_t bytes_sent = 0;
  size_t next_sample = 0;  // pcm_samples
  v1::GenerateRequest request;
  std::string chunk;
  for (;;) {
    if (stopped()) break;
    chunk.clear();
    if (input.pcm_source != nullptr) {
      chunk.resize(chunk_bytes);
      size_t n = 0;
      bool end = false;
      while (n == 0 && !end) {
        absl::StatusOr<size_t> read =
            input.pcm_source->Read(chunk.data(), chunk.size(), absl::Milliseconds(50), &end);
        if (!read.ok()) {
          {
            std::lock_guard<std::mutex> lock(mu_);
            send_error_ = read.status();
          }
          Cancel();
          return false;
        }
        n = *read;
        if (n == 0 && !end) {
          if (stopped()) end = true;
          std::lock_guard<std::mutex> lock(mu_);
          if (cancelled_) return false;
        }
      }
      chunk.resize(n);
    } else if (!input.pcm_bytes.empty()) {
      const size_t at = std::min(input.pcm_bytes.size(), static_cast<size_t>(bytes_sent));
      chunk = input.pcm_bytes.substr(at, chunk_bytes);
    } else {
      const size_t n = std::min<size_t>(chunk_frames, input.pcm_samples.size() - next_sample);
      AppendF32Le(input.pcm_samples.data() + next_sample, n, &chunk);
      next_sample += n;
    }
    if (chunk.empty()) break;  // the input ended
    const int64_t end_sample = (bytes_sent + static_cast<int64_t>(chunk.size())) / bytes_per_frame;
    if (pace > 0) {
      // The chunk's last sample exists `end_sample / rate` seconds into the music.
      const auto due = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(end_sample / (rate * pace)));
      if (!WaitUntil(due, send.stop_input)) return false;
      if (stopped()) break;
    }
    request.Clear();
    request.mutable_audio()->set_data(chunk);
    pcm_log_->RecordSent(end_sample, LatencyClock::now());
    if (!bidi_->Write(request)) return false;
    bytes_sent += static_cast<int64_t>(chunk.size());
  }
  pcm_log_->MarkEnded();
  return true;
}

// ---- DanceClient ----------------------------------------------------------------------------

std::unique_ptr<DanceClient> DanceClient::Connect(const std::string& address) {
  return *Connect(address, ChannelSecurity{});  // plaintext reads no file: it cannot fail
}

absl::StatusOr<std::unique_ptr<DanceClient>> DanceClient::Connect(const std::string& address,
                                                                  const ChannelSecurity& security) {
  grpc::ChannelArguments arguments;
  // Feature responses of long files are large (60 fps: ~105 KB per second of audio; the server
  // keeps them under 1.5 GiB); a cap all the same, so that a bad server cannot exhaust memory.
  arguments.SetMaxReceiveMessageSize(1536 << 20);
  arguments.SetMaxSendMessageSize(-1);
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (security.tls) {
    constexpr int64_t kMaxPemBytes = 1 << 20;
    grpc::SslCredentialsOptions options;
    if (!security.ca_file.empty()) {
      ASSIGN_OR_RETURN(options.pem_root_certs, ReadFile(security.ca_file, kMaxPemBytes));
    }
    if (security.cert_file.empty() != security.key_file.empty()) {
      return absl::InvalidArgumentError("a client certificate needs both --cert and --key");
    }
    if (!security.cert_file.empty()) {
      ASSIGN_OR_RETURN(options.pem_cert_chain, ReadFile(security.cert_file, kMaxPemBytes));
      ASSIGN_OR_RETURN(options.pem_private_key, ReadFile(security.key_file, kMaxPemBytes));
    }
    credentials = grpc::SslCredentials(options);
  } else if (!security.ca_file.empty() || !security.cert_file.empty()) {
    return absl::InvalidArgumentError("--ca, --cert and --key need --tls");
  }
  return std::make_unique<DanceClient>(grpc::CreateCustomChannel(address, credentials, arguments));
}

DanceClient::DanceClient(std::shared_ptr<grpc::Channel> channel)
    : channel_(std::move(channel)), stub_(v1::DanceService::NewStub(channel_)) {}

std::unique_ptr<GenerateStream> DanceClient::StartGenerate(v1::GenerateOptions options,
                                                           MusicInput input,
                                                           const SendOptions& send,
                                                           const CallOptions& call) {
  std::unique_ptr<GenerateStream> stream(new GenerateStream());
  ApplyCallOptions(call, &stream->context_);
  if (input.kind == MusicInput::Kind::kAudio) {
    options.set_input(v1::INPUT_KIND_AUDIO);
  } else if (input.kind == MusicInput::Kind::kPcm) {
    options.set_input(v1::INPUT_KIND_PCM);
    *options.mutable_pcm() = input.pcm_format;
    stream->pcm_log_ = std::make_shared<PcmSendLog>(input.pcm_format.sample_rate_hz());
  } else {
    options.set_input(v1::INPUT_KIND_FEATURES);
    if (send.declare_frame_count && options.music_frames() == 0)
      options.set_music_frames(input.num_frames());
  }
  stream->bidi_ = stub_->Generate(&stream->context_);
  GenerateStream* raw = stream.get();
  stream->sender_ =
      std::thread([raw, options = std::move(options), input = std::move(input), send]() mutable {
        raw->SendInput(std::move(options), std::move(input), send);
      });
  return stream;
}

std::unique_ptr<GenerateStream> DanceClient::StartGenerateFromAudio(v1::GenerateOptions options,
                                                                    std::string audio,
                                                                    const CallOptions& call) {
  std::unique_ptr<GenerateStream> stream(new GenerateStream());
  ApplyCallOptions(call, &stream->context_);
  v1::GenerateFromAudioRequest request;
  *request.mutable_options() = std::move(options);
  request.set_audio(std::move(audio));
  stream->reader_ = stub_->GenerateFromAudio(&stream->context_, request);
  return stream;
}

absl::Status DanceClient::Consume(GenerateStream& stream, const GenerateCallbacks& callbacks) {
  v1::GenerateResponse response;
  bool header_seen = false;
  bool summary_seen = false;
  int64_t next_frame = 0;
  absl::Status protocol_error;
  while (protocol_error.ok() && stream.Read(&response)) {
    switch (response.payload_case()) {
      case v1::GenerateResponse::kHeader:
        if (header_seen) protocol_error = absl::InternalError("the server sent a second header");
        header_seen = true;
        if (protocol_error.ok() && callbacks.on_header) callbacks.on_header(response.header());
        break;
      case v1::GenerateResponse::kMotion:
        if (!header_seen || summary_seen) {
          protocol_error = absl::InternalError("the server sent motion outside header..summary");
        } else if (response.motion().first_frame() != next_frame) {
          protocol_error = absl::InternalError(
              absl::StrCat("the server sent frame ", response.motion().first_frame(),
                           " where frame ", next_frame, " was due"));
        } else {
          next_frame += response.motion().num_frames();
          if (callbacks.on_motion) callbacks.on_motion(response.motion());
        }
        break;
      case v1::GenerateResponse::kSummary:
        summary_seen = true;
        if (callbacks.on_summary) callbacks.on_summary(response.summary());
        break;
      case v1::GenerateResponse::PAYLOAD_NOT_SET:
        protocol_error = absl::InternalError("the server sent an empty message");
        break;
    }
  }
  if (!protocol_error.ok()) {
    stream.Cancel();
    stream.Finish().IgnoreError();  // the protocol error is what gets reported
    return protocol_error;
  }
  absl::Status status = stream.Finish();
  if (status.ok() && !summary_seen)
    return absl::InternalError("the stream ended without a summary");
  return status;
}

absl::StatusOr<GenerationResult> DanceClient::Collect(GenerateStream& stream) {
  GenerationResult result;
  GenerateCallbacks callbacks;
  callbacks.on_header = [&](const v1::StreamHeader& header) { result.header = header; };
  callbacks.on_motion = [&](const v1::MotionChunk& motion) {
    result.joints.insert(result.joints.end(), motion.joints().begin(), motion.joints().end());
    result.codes_up.insert(result.codes_up.end(), motion.codes_up().begin(),
                           motion.codes_up().end());
    result.codes_down.insert(result.codes_down.end(), motion.codes_down().begin(),
                             motion.codes_down().end());
    result.local_rotations.insert(result.local_rotations.end(), motion.local_rotations().begin(),
                                  motion.local_rotations().end());
    result.root_positions.insert(result.root_positions.end(), motion.root_positions().begin(),
                                 motion.root_positions().end());
    result.foot_contacts.insert(result.foot_contacts.end(), motion.foot_contacts().begin(),
                                motion.foot_contacts().end());
  };
  callbacks.on_summary = [&](const v1::GenerationSummary& summary) { result.summary = summary; };
  absl::Status status = Consume(stream, callbacks);
  if (!status.ok()) return status;
  result.frame_latency_seconds = stream.frame_latency_seconds();
  return result;
}

absl::StatusOr<v1::GetModelInfoResponse> DanceClient::GetModelInfo(const CallOptions& call) {
  return GetModelInfo("", call);
}

absl::StatusOr<v1::GetModelInfoResponse> DanceClient::GetModelInfo(const std::string& model,
                                                                   const CallOptions& call) {
  grpc::ClientContext context;
  ApplyCallOptions(call, &context);
  v1::GetModelInfoRequest request;
  request.set_model(model);
  v1::GetModelInfoResponse response;
  grpc::Status status = stub_->GetModelInfo(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return response;
}

absl::StatusOr<v1::ListModelsResponse> DanceClient::ListModels(const CallOptions& call) {
  grpc::ClientContext context;
  ApplyCallOptions(call, &context);
  v1::ListModelsResponse response;
  grpc::Status status = stub_->ListModels(&context, v1::ListModelsRequest(), &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return response;
}

absl::StatusOr<v1::ExtractFeaturesResponse> DanceClient::ExtractFeatures(std::string audio,
                                                                         v1::FeatureProfile profile,
                                                                         const CallOptions& call) {
  grpc::ClientContext context;
  ApplyCallOptions(call, &context);
  v1::ExtractFeaturesRequest request;
  request.set_audio(std::move(audio));
  request.set_profile(profile);
  v1::ExtractFeaturesResponse response;
  grpc::Status status = stub_->ExtractFeatures(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return response;
}

absl::StatusOr<v1::ExportDanceResponse> DanceClient::ExportDance(
    const v1::ExportDanceRequest& request, const CallOptions& call) {
  grpc::ClientContext context;
  ApplyCallOptions(call, &context);
  v1::ExportDanceResponse response;
  grpc::Status status = stub_->ExportDance(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return response;
}

absl::StatusOr<bool> DanceClient::CheckHealth(const std::string& service, const CallOptions& call) {
  grpc::ClientContext context;
  ApplyCallOptions(call, &context);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::Status status = health->Check(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

}  // namespace bailando::client
