// HTTP/JSON beside gRPC (docs/service.md, "HTTP/JSON gateway"), and the web page's static files.
//
// Every API request becomes a call of the same bailando.v1.DanceService on the server's
// in-process channel: authentication, admission, batching, time limits, the memory budget and
// the metrics are the gRPC path's own, and the gateway only translates (query parameters and
// bodies to requests, responses to protobuf's JSON mapping, gRPC status codes to HTTP ones).
//   GET  /v1/model?model=name[:version]  -> GetModelInfoResponse as JSON
//   GET  /v1/models                      -> ListModelsResponse as JSON
//   POST /v1/generate?<options>          audio file body -> application/x-ndjson, one
//                                        GenerateResponse per line as it is generated
//   POST /v1/features?profile=...        audio file body -> ExtractFeaturesResponse as JSON
//   POST /v1/export?format=bvh|glb       ExportDanceRequest as JSON -> the file
//   GET  /v1/live                        a WebSocket carrying one live (PCM) Generate call
//                                        (service/http/live_socket.h)
//   GET  /livez, /readyz, /healthz       the probes of the metrics port (health_probes.h)
//   GET  /, /app.js, ...                 the web page (web_root)
// Errors: {"error": {"code": "INVALID_ARGUMENT", "message": "..."}} with the matching HTTP status
// (503 with Retry-After; a body over max_body_bytes 413).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "bailando/v1/dance.pb.h"
#include "service/http/gateway_json.h"  // HttpStatusFor
#include "service/http/health_probes.h"

namespace bailando::service {

class GatewayConnections;
class HttpRequestProcessor;
class LiveSockets;

struct HttpGatewayOptions {
  std::string listen_address;  // "host:port" (port 0 = any free port)
  // HTTPS with the gRPC port's PEM files (ServerConfig's tls_*): the same certificate, and with a
  // client CA the same mTLS. Empty = plain HTTP.
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_client_ca_file;
  // The page's files (index.html at /); empty or missing = the API only.
  std::string web_root;
  // Access-Control-Allow-Origin for the API; empty = no CORS headers (same-origin only).
  std::string cors_origin;
  // Connections served at once. A generation (or a live socket) holds its thread while it
  // streams, so this bounds the HTTP streams; later connections wait in the accept queue.
  int threads = 16;
  // Largest request body: the audio limit plus room for an export request's JSON.
  int64_t max_body_bytes = 64 << 20;
  // Largest audio body (/v1/generate, /v1/features): the service's max_audio_bytes, so that an
  // audio file over it is a 413 however it is sent. 0 = max_body_bytes.
  int64_t max_audio_bytes = 0;
  // A generation's audio body goes on to the service in messages of this size as it arrives
  // (below the service's max_message_bytes); also the largest message up the live socket.
  int64_t audio_chunk_bytes = 1 << 20;
  // A socket read or write that makes no progress this long ends the connection (a client that
  // stops sending its body, or stops reading the dance; the latter cancels the generation).
  int read_timeout_seconds = 30;
  int write_timeout_seconds = 30;
  // /livez, /readyz and /healthz: the same answers as the metrics port's.
  HealthProbes probes;
};

class HttpGateway {
 public:
  // Binds the address and serves until Stop(). `channel` reaches the DanceService (the server's
  // in-process channel).
  static absl::StatusOr<std::unique_ptr<HttpGateway>> Start(const HttpGatewayOptions& options,
                                                            std::shared_ptr<grpc::Channel> channel);
  ~HttpGateway();  // Stop()
  HttpGateway(const HttpGateway&) = delete;
  HttpGateway& operator=(const HttpGateway&) = delete;

  // Stops accepting and waits for the request threads (streams in flight end when the gRPC
  // server cancels their calls).
  void Stop();
  int port() const { return port_; }
  // Whether web_root exists and is served at /.
  bool serves_page() const { return serves_page_; }
  const std::string& web_root() const { return web_root_; }

 private:
  HttpGateway() = default;

  // Destroyed in reverse: the connections (whose threads use the rest) first.
  std::unique_ptr<HttpRequestProcessor> processor_;  // httplib's routes and request handling
  std::shared_ptr<void> routes_;                     // the handlers' state
  std::unique_ptr<LiveSockets> live_;
  std::unique_ptr<GatewayConnections> connections_;
  int port_ = 0;
  bool serves_page_ = false;
  std::string web_root_;
};

// GenerateOptions from query parameters named like its fields (proto or JSON names, nested
// fields with a dot: output.rotations=true; enums by name or number; repeated fields comma-
// separated), over an optional `options` parameter holding the whole message as JSON.
// INVALID_ARGUMENT naming the parameter.
absl::StatusOr<v1::GenerateOptions> GenerateOptionsFromQuery(
    const std::multimap<std::string, std::string>& params);

}  // namespace bailando::service
