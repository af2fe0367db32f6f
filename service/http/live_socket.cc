// The live WebSocket (see live_socket.h): websocketpp's protocol core with no transport of its
// own (its iostream transport: the gateway's connection feeds it bytes and writes what it
// produces), over one Generate call on the in-process channel.
#include "service/http/live_socket.h"

#include <sys/socket.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include <websocketpp/config/core.hpp>
#include <websocketpp/server.hpp>

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "bailando/v1/dance.grpc.pb.h"
#include "service/http/gateway_json.h"

namespace bailando::service {
namespace {

// websocketpp's transport-free server, thread-safe (a socket's call writes from its own thread),
// silent (the service logs and meters the call).
struct SocketConfig : websocketpp::config::core {
  using concurrency_type = websocketpp::concurrency::basic;
  static const websocketpp::log::level elog_level = websocketpp::log::elevel::none;
  static const websocketpp::log::level alog_level = websocketpp::log::alevel::none;
  static const bool enable_multithreading = true;
};
using Endpoint = websocketpp::server<SocketConfig>;
using Connection = Endpoint::connection_ptr;
namespace close_code = websocketpp::close::status;

constexpr char kProtocol[] = "bailando.v1";
constexpr char kBearerPrefix[] = "bailando.bearer.";
// websocketpp buffers a message up to this many times our limit before it refuses it itself
// (1009 without our JSON): messages just over the limit get the JSON error.
constexpr int64_t kHardLimitFactor = 4;
// After the server's close frame, how long the client has to answer before the connection is cut.
constexpr auto kCloseAnswerTime = std::chrono::seconds(2);
constexpr size_t kReadBytes = 16 << 10;

// A gRPC status's close code: 4000 + its HTTP status, the code range RFC 6455 leaves to
// applications (4400 INVALID_ARGUMENT, 4401 UNAUTHENTICATED, 4429 RESOURCE_EXHAUSTED, ...).
int CloseCodeFor(grpc::StatusCode code) { return 4000 + HttpStatusFor(code); }

// Bytes per sample frame (all channels) of a valid PCM format; 0 when the format is not valid (the
// service refuses those options, naming the field).
int64_t SampleFrameBytes(const v1::PcmFormat& pcm) {
  const int64_t sample = pcm.encoding() == v1::PCM_ENCODING_S16LE   ? 2
                         : pcm.encoding() == v1::PCM_ENCODING_F32LE ? 4
                                                                    : 0;
  return pcm.channels() > 0 ? sample * pcm.channels() : 0;
}

class LiveSocket {
 public:
  LiveSocket(httplib::Stream& stream, Endpoint& endpoint, v1::DanceService::Stub& stub,
             const LiveSocketOptions& options)
      : stream_(stream), stub_(stub), options_(options), connection_(endpoint.get_connection()) {}

  void Run() {
    SetHandlers();
    connection_->start();  // waits for the upgrade request
    std::vector<char> buffer(kReadBytes);
    while (!closed()) {
      const ssize_t n = stream_.read(buffer.data(), buffer.size());
      if (n <= 0) {
        // The client went away, or stalled past the read timeout.
        if (n == 0) {
          connection_->eof();
        } else {
          connection_->fatal_error();
        }
        break;
      }
      connection_->read_all(buffer.data(), static_cast<size_t>(n));
    }
    MarkClosed();
    if (call_ != nullptr) context_.TryCancel();  // the socket is gone: free the slot now
    if (responder_.joinable()) responder_.join();
  }

 private:
  enum class Phase { kOptions, kMusic, kMusicEnded };

  void SetHandlers() {
    connection_->set_write_handler([this](websocketpp::connection_hdl, const char* data,
                                          size_t size) { return WriteAll(data, size); });
    connection_->set_validate_handler([this](websocketpp::connection_hdl) { return Validate(); });
    connection_->set_open_handler([this](websocketpp::connection_hdl) { StartCall(); });
    connection_->set_message_handler(
        [this](websocketpp::connection_hdl, Endpoint::message_ptr message) { OnMessage(message); });
    connection_->set_close_handler([this](websocketpp::connection_hdl) { MarkClosed(); });
    connection_->set_fail_handler([this](websocketpp::connection_hdl) { MarkClosed(); });
  }

  std::error_code WriteAll(const char* data, size_t size) {
    size_t done = 0;
    while (done < size) {
      const ssize_t n = stream_.write(data + done, size - done);
      if (n <= 0)
        return websocketpp::transport::iostream::error::make_error_code(
            websocketpp::transport::iostream::error::bad_stream);
      done += static_cast<size_t>(n);
    }
    return {};
  }

  // The upgrade request: its origin, the subprotocol to select, the credentials.
  bool Validate() {
    const std::string origin = connection_->get_request_header("Origin");
    const std::string own = absl::StrCat(options_.tls ? "https://" : "http://",
                                         connection_->get_request_header("Host"));
    if (!origin.empty() && origin != own && origin != options_.cors_origin) {
      connection_->set_status(websocketpp::http::status_code::forbidden);
      connection_->set_body(ErrorJson(grpc::StatusCode::PERMISSION_DENIED,
                                      "the live socket does not serve this Origin"));
      return false;
    }
    authorization_ = connection_->get_request_header("Authorization");
    for (const std::string& offered : connection_->get_requested_subprotocols()) {
      if (offered == kProtocol) {
        connection_->select_subprotocol(kProtocol);
      } else if (absl::StartsWith(offered, kBearerPrefix)) {
        std::string token;
        if (absl::WebSafeBase64Unescape(offered.substr(sizeof(kBearerPrefix) - 1), &token)) {
          authorization_ = absl::StrCat("Bearer ", token);
        }
      }
    }
    connection_->replace_header("Server", "bailando-server");
    return true;
  }

  // The call starts with the socket: the service checks the credentials at once and holds it as
  // a call waiting for its options (max_pending_calls, idle_timeout).
  void StartCall() {
    if (!authorization_.empty()) context_.AddMetadata("authorization", authorization_);
    call_ = stub_.Generate(&context_);
    responder_ = std::thread([this] { Respond(); });
  }

  void OnMessage(const Endpoint::message_ptr& message) {
    if (closing()) return;
    const std::string& payload = message->get_payload();
    const bool text = message->get_opcode() == websocketpp::frame::opcode::text;
    if (static_cast<int64_t>(payload.size()) > options_.max_message_bytes) {
      return Refuse(close_code::message_too_big,
                    absl::StrCat("a message of ", payload.size(), " bytes passes the limit of ",
                                 options_.max_message_bytes, " bytes"));
    }
    switch (phase_) {
      case Phase::kOptions:
        if (!text) {
          return Refuse(close_code::unsupported_data,
                        "binary data before the options: the first message is GenerateOptions "
                        "as JSON text");
        }
        return OnOptions(payload);
      case Phase::kMusic:
        if (text) {
          return Refuse(close_code::unsupported_data,
                        "a text message after the options: PCM goes in binary messages (an "
                        "empty one ends the music)");
        }
        return OnPcm(payload);
      case Phase::kMusicEnded:
        return Refuse(close_code::unsupported_data,
                      "a message after the music ended (the empty binary message)");
    }
  }

  void OnOptions(const std::string& json) {
    v1::GenerateRequest request;
    v1::GenerateOptions& options = *request.mutable_options();
    const absl::Status parsed =
        FromJson(json, &options, "the first message is not GenerateOptions as JSON");
    if (!parsed.ok()) return Refuse(close_code::invalid_payload, std::string(parsed.message()));
    if (options.input() == v1::INPUT_KIND_UNSPECIFIED) options.set_input(v1::INPUT_KIND_PCM);
    if (options.input() != v1::INPUT_KIND_PCM) {
      return Refuse(CloseCodeFor(grpc::StatusCode::INVALID_ARGUMENT),
                    "options.input: the live socket takes INPUT_KIND_PCM (or leave input out); "
                    "send files to POST /v1/generate");
    }
    frame_bytes_ = SampleFrameBytes(options.pcm());
    phase_ = Phase::kMusic;
    Write(request);
  }

  void OnPcm(const std::string& pcm) {
    if (pcm.empty()) {
      phase_ = Phase::kMusicEnded;
      std::lock_guard<std::mutex> lock(write_mu_);
      if (!call_over_) call_->WritesDone();
      return;
    }
    if (frame_bytes_ > 0 && pcm.size() % static_cast<size_t>(frame_bytes_) != 0) {
      return Refuse(
          close_code::invalid_payload,
          absl::StrCat("a PCM message of ", pcm.size(), " bytes is not a whole number of samples (",
                       frame_bytes_, " bytes per sample of all channels)"));
    }
    v1::GenerateRequest request;
    request.mutable_audio()->set_data(pcm);
    Write(request);
  }

  // A message the call cannot take any more (it ended) is dropped: the responder reports why.
  void Write(const v1::GenerateRequest& request) {
    std::lock_guard<std::mutex> lock(write_mu_);
    if (!call_over_) call_->Write(request);
  }

  // The responses, then the close that says how the call ended.
  void Respond() {
    v1::GenerateResponse response;
    while (call_->Read(&response)) {
      if (closing()) continue;  // drain: the socket is closing
      // A send fails only once the connection is closing, which the loop then sees.
      connection_->send(ToJson(response), websocketpp::frame::opcode::text);
    }
    grpc::Status status;
    {
      std::lock_guard<std::mutex> lock(write_mu_);  // no Write in flight
      call_over_ = true;
      status = call_->Finish();
    }
    if (status.ok()) {
      Close(close_code::normal, "", "");
    } else {
      Fail(status);
    }
    // The client answers the close frame with its own; one that does not is cut off.
    std::unique_lock<std::mutex> lock(mu_);
    if (!cv_.wait_for(lock, kCloseAnswerTime, [this] { return closed_; })) {
      ::shutdown(stream_.socket(), SHUT_RDWR);  // wakes the reading thread
    }
  }

  // An error of the call: its JSON, then 4000 + its HTTP status.
  void Fail(const grpc::Status& status) {
    Close(CloseCodeFor(status.error_code()), StatusCodeName(status.error_code()),
          ErrorJson(status.error_code(), status.error_message()));
  }

  // A message the socket refuses (INVALID_ARGUMENT, closed with `code`); the call is cancelled,
  // which frees its slot.
  void Refuse(int code, const std::string& message) {
    Close(code, StatusCodeName(grpc::StatusCode::INVALID_ARGUMENT),
          ErrorJson(grpc::StatusCode::INVALID_ARGUMENT, message));
    context_.TryCancel();
  }

  // Sends `error_json` (unless empty) and the close frame; only the first close counts.
  void Close(int code, const std::string& reason, const std::string& error_json) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closing_) return;
      closing_ = true;
    }
    if (!error_json.empty()) connection_->send(error_json, websocketpp::frame::opcode::text);
    websocketpp::lib::error_code ignored;  // the connection ended already
    connection_->close(static_cast<websocketpp::close::status::value>(code), reason, ignored);
  }

  void MarkClosed() {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = true;
    closed_ = true;
    cv_.notify_all();
  }
  bool closed() {
    std::lock_guard<std::mutex> lock(mu_);
    return closed_;
  }
  bool closing() {
    std::lock_guard<std::mutex> lock(mu_);
    return closing_;
  }

  httplib::Stream& stream_;
  v1::DanceService::Stub& stub_;
  const LiveSocketOptions& options_;
  Connection connection_;
  std::string authorization_;

  // The reading thread's state (websocketpp calls the message handler there).
  Phase phase_ = Phase::kOptions;
  int64_t frame_bytes_ = 0;

  grpc::ClientContext context_;  // outlives call_
  std::unique_ptr<grpc::ClientReaderWriter<v1::GenerateRequest, v1::GenerateResponse>> call_;
  std::thread responder_;
  std::mutex write_mu_;  // Write / WritesDone against Finish
  bool call_over_ = false;

  std::mutex mu_;
  std::condition_variable cv_;
  bool closing_ = false;  // a close frame was sent or received: send nothing more
  bool closed_ = false;   // the connection is over
};

}  // namespace

struct LiveSockets::Shared {
  Shared(const LiveSocketOptions& socket_options, std::shared_ptr<grpc::Channel> channel)
      : options(socket_options), stub(v1::DanceService::NewStub(std::move(channel))) {
    endpoint.set_max_message_size(static_cast<size_t>(options.max_message_bytes) *
                                  kHardLimitFactor);
  }
  const LiveSocketOptions options;
  const std::unique_ptr<v1::DanceService::Stub> stub;
  Endpoint endpoint;
};

LiveSockets::LiveSockets(const LiveSocketOptions& options, std::shared_ptr<grpc::Channel> channel)
    : shared_(std::make_unique<Shared>(options, std::move(channel))) {}

LiveSockets::~LiveSockets() = default;

void LiveSockets::Serve(httplib::Stream& stream) {
  LiveSocket socket(stream, shared_->endpoint, *shared_->stub, shared_->options);
  socket.Run();
}

std::string BearerSubprotocol(const std::string& token) {
  return absl::StrCat(kBearerPrefix, absl::WebSafeBase64Escape(token));
}

}  // namespace bailando::service
