// The HTTP/JSON gateway (cpp-httplib on its own threads) over the in-process gRPC channel.
#include "service/http/http_gateway.h"

#include <httplib.h>

#include <algorithm>
#include <optional>
#include <utility>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "bailando/v1/dance.grpc.pb.h"
#include "service/http/gateway_connections.h"
#include "service/http/gateway_json.h"
#include "service/http/live_socket.h"
#include "service/http/metrics_http.h"

namespace bailando::service {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;

constexpr char kJson[] = "application/json";
constexpr char kNdjson[] = "application/x-ndjson";
// The live WebSocket (service/http/live_socket.h).
constexpr char kLivePath[] = "/v1/live";

// ---- status and JSON ----------------------------------------------------------------------

void SetError(httplib::Response& response, grpc::StatusCode code, const std::string& message) {
  response.status = HttpStatusFor(code);
  // A 503 (loading, draining) tells the client when to try again (health_probes.h).
  if (response.status == 503) response.set_header("Retry-After", kRetryAfterSeconds);
  response.set_content(ErrorJson(code, message), kJson);
}

// A body over the gateway's limit: 413, and the connection is not reused (the rest of the body
// is not read).
void SetTooLarge(httplib::Response& response, const std::string& message) {
  SetError(response, grpc::StatusCode::INVALID_ARGUMENT, message);
  response.status = 413;
  response.set_header("Connection", "close");
}

void SetError(httplib::Response& response, const grpc::Status& status) {
  SetError(response, status.error_code(), status.error_message());
}

// ---- calls ----------------------------------------------------------------------------------

// The caller's credentials travel with the call: the service checks them as for gRPC clients.
void ForwardCredentials(const httplib::Request& request, grpc::ClientContext* context) {
  if (request.has_header("Authorization")) {
    context->AddMetadata("authorization", request.get_header_value("Authorization"));
  }
}

// A Generate call from an HTTP request. The destructor ends a call the HTTP side abandoned
// (client gone, write failed): cancel, drain, Finish, so that the server frees the slot at once.
class GenerateCall {
 public:
  GenerateCall(v1::DanceService::Stub& stub, const httplib::Request& request) {
    ForwardCredentials(request, &context_);
    stream_ = stub.Generate(&context_);
  }
  ~GenerateCall() {
    if (finished_) return;
    context_.TryCancel();
    v1::GenerateResponse ignored;
    while (stream_->Read(&ignored)) {
    }
    stream_->Finish();
  }
  bool Write(const v1::GenerateRequest& message) { return stream_->Write(message); }
  bool WritesDone() { return stream_->WritesDone(); }
  bool Read(v1::GenerateResponse* message) { return stream_->Read(message); }
  void Cancel() { context_.TryCancel(); }
  // After Read returned false: the call's status.
  grpc::Status Finish() {
    finished_ = true;
    return stream_->Finish();
  }

 private:
  grpc::ClientContext context_;  // outlives stream_
  std::unique_ptr<grpc::ClientReaderWriter<v1::GenerateRequest, v1::GenerateResponse>> stream_;
  bool finished_ = false;
};

enum class BodyRead { kOk, kEndedEarly, kTooLarge };

// Reads the whole body (for unary requests) into `out`, within `limit` bytes. A body over the
// limit is read on (and dropped) up to `drain_limit` bytes, so that the client, which sends its
// whole body before it reads the answer, gets the 413 instead of a reset connection.
BodyRead ReadBody(const httplib::ContentReader& content_reader, int64_t limit, int64_t drain_limit,
                  std::string* out) {
  bool too_large = false;
  int64_t seen = 0;
  const bool read = content_reader([&](const char* data, size_t length) {
    seen += static_cast<int64_t>(length);
    if (seen > limit) {
      too_large = true;
      out->clear();
      return seen <= drain_limit;
    }
    out->append(data, length);
    return true;
  });
  if (too_large) return BodyRead::kTooLarge;
  return read ? BodyRead::kOk : BodyRead::kEndedEarly;
}

class Routes {
 public:
  Routes(const HttpGatewayOptions& options, std::shared_ptr<grpc::Channel> channel)
      : options_(options), stub_(v1::DanceService::NewStub(channel)) {}

  void Register(httplib::Server& http) {
    // Probes, without a token: the metrics port's answers (health_probes.h).
    RegisterHealthProbes(options_.probes, http);
    http.Get("/v1/model", [this](const httplib::Request& request, httplib::Response& response) {
      GetModel(request, response);
    });
    http.Get("/v1/models", [this](const httplib::Request& request, httplib::Response& response) {
      ListModels(request, response);
    });
    // The live socket's path without an upgrade (a plain GET): 426, saying what it is.
    http.Get(kLivePath, [](const httplib::Request&, httplib::Response& response) {
      SetError(response, grpc::StatusCode::INVALID_ARGUMENT,
               "GET /v1/live is a WebSocket: connect with Upgrade: websocket");
      response.status = 426;
      response.set_header("Upgrade", "websocket");
      response.set_header("Connection", "Upgrade");
    });
    http.Post("/v1/generate", [this](const httplib::Request& request, httplib::Response& response,
                                     const httplib::ContentReader& reader) {
      Generate(request, response, reader);
    });
    http.Post("/v1/features", [this](const httplib::Request& request, httplib::Response& response,
                                     const httplib::ContentReader& reader) {
      Features(request, response, reader);
    });
    http.Post("/v1/export",
              [this](const httplib::Request& request, httplib::Response& response,
                     const httplib::ContentReader& reader) { Export(request, response, reader); });
  }

 private:
  // A body the gateway cannot take: multipart forms (send the file itself) or over the limit
  // by its declared length. Sets the error and returns false.
  // (A declared length over a route's smaller audio limit is read on and refused with 413 by the
  // route, so that the client gets the answer rather than a reset connection.)
  bool AcceptBody(const httplib::Request& request, httplib::Response& response) {
    const int64_t limit = options_.max_body_bytes;
    if (request.is_multipart_form_data()) {
      SetError(response, grpc::StatusCode::INVALID_ARGUMENT,
               "send the file itself as the request body, not a multipart form");
      response.set_header("Connection", "close");
      return false;
    }
    int64_t declared = 0;
    if (request.has_header("Content-Length") &&
        absl::SimpleAtoi(request.get_header_value("Content-Length"), &declared) &&
        declared > limit) {
      SetTooLarge(response,
                  absl::StrCat("the body has ", declared, " bytes; the limit is ", limit));
      return false;
    }
    return true;
  }

  int64_t audio_limit() const {
    return options_.max_audio_bytes > 0 ? options_.max_audio_bytes : options_.max_body_bytes;
  }

  // After ReadBody: false (with the error set) unless the whole body was read.
  bool BodyAccepted(BodyRead read, int64_t limit, httplib::Response& response) {
    if (read == BodyRead::kOk) return true;
    if (read == BodyRead::kTooLarge) {
      SetTooLarge(response, absl::StrCat("the body passes the limit of ", limit, " bytes"));
    } else {
      response.set_header("Connection", "close");
      SetError(response, grpc::StatusCode::INVALID_ARGUMENT, "the request body ended early");
    }
    return false;
  }

  void GetModel(const httplib::Request& request, httplib::Response& response) {
    grpc::ClientContext context;
    ForwardCredentials(request, &context);
    v1::GetModelInfoRequest info_request;
    info_request.set_model(request.get_param_value("model"));  // ?model=name[:version]
    v1::GetModelInfoResponse info;
    const grpc::Status status = stub_->GetModelInfo(&context, info_request, &info);
    if (!status.ok()) return SetError(response, status);
    response.set_content(ToJson(info), kJson);
  }

  void ListModels(const httplib::Request& request, httplib::Response& response) {
    grpc::ClientContext context;
    ForwardCredentials(request, &context);
    v1::ListModelsResponse models;
    const grpc::Status status = stub_->ListModels(&context, v1::ListModelsRequest(), &models);
    if (!status.ok()) return SetError(response, status);
    response.set_content(ToJson(models), kJson);
  }

  void Generate(const httplib::Request& request, httplib::Response& response,
                const httplib::ContentReader& reader) {
    const int64_t limit = audio_limit();
    if (!AcceptBody(request, response)) return;
    absl::StatusOr<v1::GenerateOptions> options = GenerateOptionsFromQuery(request.params);
    if (options.ok() && options->input() != v1::INPUT_KIND_UNSPECIFIED) {
      options = absl::InvalidArgumentError("input: the body is the audio file; do not set input");
    }
    if (!options.ok()) {
      // The body is not read: the connection cannot carry another request.
      response.set_header("Connection", "close");
      return SetError(response, grpc::StatusCode::INVALID_ARGUMENT,
                      std::string(options.status().message()));
    }
    options->set_input(v1::INPUT_KIND_AUDIO);

    auto call = std::make_shared<GenerateCall>(*stub_, request);
    v1::GenerateRequest message;
    *message.mutable_options() = *options;
    bool open = call->Write(message);
    // The body goes on in chunks as it arrives: the service buffers (and budgets) it, not us.
    std::string chunk;
    int64_t body_bytes = 0;
    const auto send_chunk = [&] {
      message.mutable_audio()->set_data(std::move(chunk));
      chunk.clear();
      return call->Write(message);
    };
    // Past the limit the rest is read and dropped (up to max_body_bytes; see ReadBody).
    bool body_read = open && reader([&](const char* data, size_t length) {
                       body_bytes += static_cast<int64_t>(length);
                       if (body_bytes > limit) {
                         return body_bytes <= options_.max_body_bytes;
                       }
                       chunk.append(data, length);
                       if (static_cast<int64_t>(chunk.size()) < options_.audio_chunk_bytes)
                         return true;
                       open = send_chunk();
                       return open;
                     });
    body_read = body_read && body_bytes <= limit;
    if (open && body_read && !chunk.empty()) open = send_chunk();
    if (open && body_read) open = call->WritesDone();
    if (!body_read || !open) response.set_header("Connection", "close");
    if (open && !body_read) {
      // The body broke off or passed the limit: the server never sees a complete file.
      call->Cancel();
      if (body_bytes > limit) {
        return SetTooLarge(response,
                           absl::StrCat("the body passes the limit of ", limit, " bytes"));
      }
      return SetError(response, grpc::StatusCode::INVALID_ARGUMENT, "the request body ended early");
    }

    // Until the first message the HTTP status is open: an early error is a plain error reply.
    v1::GenerateResponse first;
    if (!call->Read(&first)) return SetError(response, call->Finish());
    response.status = 200;
    response.set_header("Cache-Control", "no-store");
    response.set_header("X-Content-Type-Options", "nosniff");
    std::optional<v1::GenerateResponse> pending = std::move(first);
    response.set_chunked_content_provider(
        kNdjson,
        [call, pending](size_t /*offset*/, httplib::DataSink& sink) mutable {
          v1::GenerateResponse next;
          std::string line;
          if (pending.has_value()) {
            line = ToJson(*pending);
            pending.reset();
          } else if (call->Read(&next)) {
            line = ToJson(next);
          } else {
            // The stream is over. After an error the status is the last line (the HTTP status
            // was sent with the header).
            const grpc::Status status = call->Finish();
            if (!status.ok()) {
              const std::string error =
                  ErrorJson(status.error_code(), status.error_message()) + "\n";
              sink.write(error.data(), error.size());
            }
            sink.done();
            return true;
          }
          line += '\n';
          if (!sink.write(line.data(), line.size())) {
            call->Cancel();  // the client is gone: free the slot now
            return false;
          }
          return true;
        },
        [call](bool success) {
          if (!success) call->Cancel();
        });
  }

  void Features(const httplib::Request& request, httplib::Response& response,
                const httplib::ContentReader& reader) {
    const int64_t limit = audio_limit();
    if (!AcceptBody(request, response)) return;
    v1::ExtractFeaturesRequest features_request;
    const std::string profile = request.get_param_value("profile");
    if (!profile.empty()) {
      const auto* profiles = v1::FeatureProfile_descriptor();
      const auto* value = profiles->FindValueByName(profile);
      if (value == nullptr) {
        response.set_header("Connection", "close");
        return SetError(response, grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat("profile: '", profile.substr(0, 64),
                                     "' is not FEATURE_PROFILE_7_5_FPS or FEATURE_PROFILE_60_FPS"));
      }
      features_request.set_profile(static_cast<v1::FeatureProfile>(value->number()));
    }
    if (!BodyAccepted(
            ReadBody(reader, limit, options_.max_body_bytes, features_request.mutable_audio()),
            limit, response)) {
      return;
    }
    grpc::ClientContext context;
    ForwardCredentials(request, &context);
    v1::ExtractFeaturesResponse features;
    const grpc::Status status = stub_->ExtractFeatures(&context, features_request, &features);
    if (!status.ok()) return SetError(response, status);
    response.set_content(ToJson(features), kJson);
  }

  void Export(const httplib::Request& request, httplib::Response& response,
              const httplib::ContentReader& reader) {
    const int64_t limit = options_.max_body_bytes;
    if (!AcceptBody(request, response)) return;
    std::string body;
    if (!BodyAccepted(ReadBody(reader, limit, limit, &body), limit, response)) return;
    v1::ExportDanceRequest export_request;
    absl::Status parsed = FromJson(body.empty() ? "{}" : body, &export_request,
                                   "body: not an ExportDanceRequest as JSON");
    body.clear();
    const std::string format = absl::AsciiStrToLower(request.get_param_value("format"));
    if (format == "bvh") {
      export_request.set_format(v1::DANCE_FILE_FORMAT_BVH);
    } else if (format == "glb") {
      export_request.set_format(v1::DANCE_FILE_FORMAT_GLB);
    } else if (!format.empty() && parsed.ok()) {
      parsed = absl::InvalidArgumentError(
          absl::StrCat("format: '", format.substr(0, 64), "' is not bvh or glb"));
    }
    if (!parsed.ok()) {
      return SetError(response, grpc::StatusCode::INVALID_ARGUMENT, std::string(parsed.message()));
    }
    grpc::ClientContext context;
    ForwardCredentials(request, &context);
    v1::ExportDanceResponse exported;
    const grpc::Status status = stub_->ExportDance(&context, export_request, &exported);
    if (!status.ok()) return SetError(response, status);
    const bool glb = exported.format() == v1::DANCE_FILE_FORMAT_GLB;
    response.set_header("Content-Disposition", glb ? "attachment; filename=\"dance.glb\""
                                                   : "attachment; filename=\"dance.bvh\"");
    response.set_header("X-Bailando-Frames", absl::StrCat(exported.num_frames()));
    response.set_header("X-Bailando-Fk-Mean-Error-Mm", absl::StrCat(exported.fk_mean_error_mm()));
    response.set_header("X-Bailando-Fk-Max-Error-Mm", absl::StrCat(exported.fk_max_error_mm()));
    response.set_content(std::move(*exported.mutable_data()),
                         glb ? "model/gltf-binary" : "text/plain; charset=utf-8");
  }

  const HttpGatewayOptions options_;
  const std::unique_ptr<v1::DanceService::Stub> stub_;
};

// ---- query parameters -> JSON ------------------------------------------------------------

const FieldDescriptor* FindField(const Descriptor* message, const std::string& name) {
  const FieldDescriptor* field = message->FindFieldByName(name);
  return field != nullptr ? field : message->FindFieldByCamelcaseName(name);
}

// One query value as the JSON value protobuf's parser takes for `field` (numbers may be quoted;
// booleans may not; enum names stay strings).
absl::StatusOr<nlohmann::json> ScalarJson(const FieldDescriptor* field, const std::string& text) {
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_BOOL:
      if (text == "true" || text == "1") return nlohmann::json(true);
      if (text == "false" || text == "0") return nlohmann::json(false);
      return absl::InvalidArgumentError("expected true or false");
    case FieldDescriptor::CPPTYPE_ENUM: {
      int number = 0;
      if (absl::SimpleAtoi(text, &number)) return nlohmann::json(number);
      return nlohmann::json(text);
    }
    case FieldDescriptor::CPPTYPE_MESSAGE:
      return absl::InvalidArgumentError("is a message: set its fields (name.field=value)");
    default:
      return nlohmann::json(text);  // numbers and strings: the parser checks and converts
  }
}

std::string ClientCaSuffix(const HttpGatewayOptions& options) {
  return options.tls_client_ca_file.empty()
             ? ""
             : absl::StrCat(" (client CA ", options.tls_client_ca_file, ")");
}

}  // namespace

absl::StatusOr<v1::GenerateOptions> GenerateOptionsFromQuery(
    const std::multimap<std::string, std::string>& params) {
  nlohmann::json root = nlohmann::json::object();
  if (auto whole = params.find("options"); whole != params.end()) {
    root = nlohmann::json::parse(whole->second, nullptr, /*allow_exceptions=*/false);
    if (!root.is_object()) {
      return absl::InvalidArgumentError("options: not a JSON object (GenerateOptions' fields)");
    }
  }
  for (const auto& [name, value] : params) {
    if (name == "options") continue;
    const std::string shown = name.substr(0, 64);
    const Descriptor* message = v1::GenerateOptions::descriptor();
    nlohmann::json* node = &root;
    const std::vector<std::string> path = absl::StrSplit(name, '.');
    for (size_t i = 0; i < path.size(); ++i) {
      const FieldDescriptor* field = message == nullptr ? nullptr : FindField(message, path[i]);
      if (field == nullptr) {
        return absl::InvalidArgumentError(
            absl::StrCat("'", shown, "' is not a GenerateOptions field"));
      }
      const std::string key = field->json_name();
      if (i + 1 < path.size()) {  // descend into a message field
        if (field->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE || field->is_repeated()) {
          return absl::InvalidArgumentError(
              absl::StrCat("'", shown, "': ", path[i], " has no fields"));
        }
        if (!(*node)[key].is_object()) (*node)[key] = nlohmann::json::object();
        node = &(*node)[key];
        message = field->message_type();
        continue;
      }
      if (field->is_repeated()) {
        nlohmann::json list = nlohmann::json::array();
        for (absl::string_view item : absl::StrSplit(value, ',', absl::SkipEmpty())) {
          absl::StatusOr<nlohmann::json> element = ScalarJson(field, std::string(item));
          if (!element.ok()) {
            return absl::InvalidArgumentError(
                absl::StrCat("'", shown, "': ", element.status().message()));
          }
          list.push_back(*std::move(element));
        }
        (*node)[key] = std::move(list);
      } else {
        absl::StatusOr<nlohmann::json> scalar = ScalarJson(field, value);
        if (!scalar.ok()) {
          return absl::InvalidArgumentError(
              absl::StrCat("'", shown, "': ", scalar.status().message()));
        }
        (*node)[key] = *std::move(scalar);
      }
    }
  }
  v1::GenerateOptions options;
  absl::Status parsed = FromJson(
      root.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), &options, "options");
  if (!parsed.ok()) return parsed;
  return options;
}

absl::StatusOr<std::unique_ptr<HttpGateway>> HttpGateway::Start(
    const HttpGatewayOptions& options, std::shared_ptr<grpc::Channel> channel) {
  std::string host;
  int port = 0;
  absl::Status split = SplitHostPort(options.listen_address, &host, &port);
  if (!split.ok())
    return absl::InvalidArgumentError(absl::StrCat("http_listen: ", split.message()));

  std::unique_ptr<HttpGateway> gateway(new HttpGateway());
  const bool tls = !options.tls_cert_file.empty();
  gateway->processor_ = MakeHttpRequestProcessor(options.tls_cert_file, options.tls_key_file,
                                                 options.tls_client_ca_file);
  httplib::Server& http = gateway->processor_->server();
  if (!http.is_valid()) {
    return absl::InvalidArgumentError(absl::StrCat("HTTP gateway: cannot use the TLS files ",
                                                   options.tls_cert_file, " and ",
                                                   options.tls_key_file, ClientCaSuffix(options)));
  }
  http.set_payload_max_length(static_cast<size_t>(options.max_body_bytes));

  gateway->web_root_ = options.web_root;
  if (!options.web_root.empty()) {
    const httplib::Headers headers = {{"X-Content-Type-Options", "nosniff"},
                                      {"Cache-Control", "no-cache"}};
    gateway->serves_page_ = http.set_mount_point("/", options.web_root, headers);
  }
  LiveSocketOptions live_options;
  live_options.max_message_bytes = options.audio_chunk_bytes;
  live_options.cors_origin = options.cors_origin;
  live_options.tls = tls;
  gateway->live_ = std::make_unique<LiveSockets>(live_options, channel);
  auto routes = std::make_shared<Routes>(options, std::move(channel));
  routes->Register(http);

  const std::string cors_origin = options.cors_origin;
  if (!cors_origin.empty()) {
    http.Options(R"(/v1/.*)", [](const httplib::Request&, httplib::Response& response) {
      response.status = 204;
      response.set_header("Access-Control-Allow-Methods", "GET, POST, OPTIONS");
      response.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type");
      response.set_header("Access-Control-Max-Age", "600");
    });
  }
  http.set_post_routing_handler(
      [cors_origin, routes](const httplib::Request& request, httplib::Response& response) {
        if (cors_origin.empty() || request.path.rfind("/v1/", 0) != 0) return;
        response.set_header("Access-Control-Allow-Origin", cors_origin);
        response.set_header("Vary", "Origin");
        response.set_header("Access-Control-Expose-Headers",
                            "X-Bailando-Frames, X-Bailando-Fk-Mean-Error-Mm, "
                            "X-Bailando-Fk-Max-Error-Mm, Content-Disposition");
      });
  // httplib's own refusals (no route, a body over the limit, ...) get the API's error shape.
  http.set_error_handler([](const httplib::Request& request, httplib::Response& response) {
    if (!response.body.empty()) return;
    const grpc::StatusCode code = response.status == 404  ? grpc::StatusCode::NOT_FOUND
                                  : response.status < 500 ? grpc::StatusCode::INVALID_ARGUMENT
                                                          : grpc::StatusCode::INTERNAL;
    response.set_content(
        ErrorJson(code, absl::StrCat("HTTP ", response.status, " for ", request.method, " ",
                                     request.path.substr(0, 128))),
        kJson);
  });
  http.set_exception_handler(
      [](const httplib::Request&, httplib::Response& response, std::exception_ptr) {
        SetError(response, grpc::StatusCode::INTERNAL, "the gateway failed on this request");
      });

  gateway->port_ = BindHttpServer(http, host, port);
  if (gateway->port_ <= 0) {
    return absl::UnavailableError(
        absl::StrCat("HTTP gateway: cannot listen on ", options.listen_address));
  }
  gateway->routes_ = std::move(routes);

  ConnectionOptions connection_options;
  connection_options.threads = options.threads;
  connection_options.read_timeout_seconds = options.read_timeout_seconds;
  connection_options.write_timeout_seconds = options.write_timeout_seconds;
  LiveSockets* live = gateway->live_.get();
  absl::StatusOr<std::unique_ptr<GatewayConnections>> connections = GatewayConnections::Start(
      gateway->processor_.get(), tls, connection_options,
      UpgradeRoute{kLivePath, [live](httplib::Stream& stream) { live->Serve(stream); }});
  if (!connections.ok()) return connections.status();
  gateway->connections_ = *std::move(connections);
  return gateway;
}

HttpGateway::~HttpGateway() { Stop(); }

void HttpGateway::Stop() {
  if (connections_ != nullptr) connections_->Stop();
}

}  // namespace bailando::service
