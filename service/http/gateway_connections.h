// The HTTP gateway's connections: its accept loop, TLS and keep-alive, with cpp-httplib's request
// processing for every request except a WebSocket upgrade.
//
// Why the gateway accepts connections itself: cpp-httplib (Debian 12's 0.11) has no WebSocket and
// no way to take a connection out of its own accept loop, and the live socket (GET /v1/live) must
// be served on the gateway's port with its TLS. So the gateway accepts on the socket httplib bound,
// speaks TLS with the context httplib's SSLServer loaded (the same certificate, key and client
// CA), and looks at each request's head before anyone reads it: an upgrade for a registered path
// goes to its handler (service/http/live_socket.cc) on the same connection; every other request
// goes to httplib's own processing (routes, static files, errors, as before), which reads the head
// again from the connection's buffer.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include <httplib.h>

#include "absl/status/statusor.h"

namespace bailando::service {

// cpp-httplib's request processing, without its accept loop: an httplib::Server or SSLServer
// (TLS: its ssl_context()) whose routes are registered as usual.
class HttpRequestProcessor {
 public:
  virtual ~HttpRequestProcessor() = default;
  virtual httplib::Server& server() = 0;
  // The socket httplib's bind_to_port() opened (the accept loop takes it over).
  virtual int listening_socket() const = 0;
  // One request read from `stream`, routed and answered by httplib. False when the connection
  // cannot carry another request (connection_closed: the client asked to close).
  virtual bool ServeRequest(httplib::Stream& stream, bool close_connection,
                            bool& connection_closed) = 0;
};

// Plain HTTP, or HTTPS with the PEM files (and with a client CA, required client certificates).
// Check server().is_valid() for unusable TLS files.
std::unique_ptr<HttpRequestProcessor> MakeHttpRequestProcessor(const std::string& tls_cert_file,
                                                               const std::string& tls_key_file,
                                                               const std::string& tls_client_ca);

// The start of a request, read but not consumed (httplib reads it again).
struct RequestHead {
  std::string method;
  std::string path;  // without the query
  // Whether the request asks to switch to the WebSocket protocol (Upgrade: websocket).
  bool websocket_upgrade = false;
};

// A WebSocket endpoint: serve(stream) runs the whole socket on the connection (its head is the
// next thing on `stream`); the connection is closed after.
struct UpgradeRoute {
  std::string path;
  std::function<void(httplib::Stream& stream)> serve;
};

struct ConnectionOptions {
  int threads = 16;  // connections served at once; more wait in the queue
  // A read or write that makes no progress this long ends the connection.
  int read_timeout_seconds = 30;
  int write_timeout_seconds = 30;
  // An idle kept-alive connection is closed after this long, or after this many requests
  // (httplib's defaults).
  int keep_alive_timeout_seconds = 5;
  int keep_alive_max_requests = 5;
};

class GatewayConnections {
 public:
  // Starts accepting on processor's listening socket. `processor` outlives this.
  static absl::StatusOr<std::unique_ptr<GatewayConnections>> Start(HttpRequestProcessor* processor,
                                                                   bool tls,
                                                                   const ConnectionOptions& options,
                                                                   UpgradeRoute upgrade);
  ~GatewayConnections();  // Stop()
  GatewayConnections(const GatewayConnections&) = delete;
  GatewayConnections& operator=(const GatewayConnections&) = delete;

  // Stops accepting, ends idle connections and waits for the ones serving a request.
  void Stop();

 private:
  GatewayConnections() = default;
  void AcceptLoop();
  void Serve(int fd);

  HttpRequestProcessor* processor_ = nullptr;
  void* ssl_context_ = nullptr;  // SSL_CTX*, or null for plain HTTP
  ConnectionOptions options_;
  UpgradeRoute upgrade_;
  int listen_fd_ = -1;
  int stop_fd_ = -1;  // an eventfd: readable once Stop() was called
  std::atomic<bool> stopping_{false};
  std::unique_ptr<httplib::ThreadPool> pool_;
  std::thread acceptor_;
};

}  // namespace bailando::service
