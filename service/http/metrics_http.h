// The metrics endpoint: GET /metrics (Prometheus text format) and the probes /livez, /readyz and
// /healthz (health_probes.h) over plain HTTP on its own port (cpp-httplib, its own threads).
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "service/http/health_probes.h"
#include "service/observability/metrics.h"

namespace httplib {
class Server;
}

namespace bailando::service {

class MetricsHttpServer {
 public:
  // Binds "host:port" (port 0 = any free port) and serves until Stop().
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(const std::string& address,
                                                                  const MetricsRegistry* registry,
                                                                  const HealthProbes& probes);
  ~MetricsHttpServer();  // Stop()
  void Stop();
  int port() const { return port_; }

 private:
  MetricsHttpServer() = default;

  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
  int port_ = 0;
};

// Splits "host:port" (IPv6 hosts in brackets) into its parts.
absl::Status SplitHostPort(const std::string& address, std::string* host, int* port);

// Binds `http` to host:port (port 0 = any free port): the bound port, or -1.
int BindHttpServer(httplib::Server& http, const std::string& host, int port);

// Serves the bound `http` on a new thread and returns once it is accepting (or after 5 s):
// cpp-httplib's stop() does nothing until the listener runs, and a stop() that came earlier
// left the thread in accept() and its join hanging (a short-lived server's shutdown did).
std::thread ListenInBackground(httplib::Server& http);

}  // namespace bailando::service
