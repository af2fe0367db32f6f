// cpp-httplib endpoint for /metrics and the probes.
#include "service/http/metrics_http.h"

#include <httplib.h>

#include <chrono>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace bailando::service {

absl::Status SplitHostPort(const std::string& address, std::string* host, int* port) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size()) {
    return absl::InvalidArgumentError(absl::StrCat("'", address, "' is not host:port"));
  }
  *host = address.substr(0, colon);
  if (host->size() >= 2 && host->front() == '[' && host->back() == ']') {
    *host = host->substr(1, host->size() - 2);
  }
  if (!absl::SimpleAtoi(address.substr(colon + 1), port) || *port < 0 || *port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat("'", address, "' has no valid port"));
  }
  if (host->empty()) *host = "0.0.0.0";
  return absl::OkStatus();
}

int BindHttpServer(httplib::Server& http, const std::string& host, int port) {
  if (port == 0) return http.bind_to_any_port(host.c_str());
  return http.bind_to_port(host.c_str(), port) ? port : -1;
}

std::thread ListenInBackground(httplib::Server& http) {
  std::thread thread([&http] { http.listen_after_bind(); });
  // is_running() turns true as the listener starts; it cannot fail on a bound socket, so the
  // bound only guards against a listener that returned at once.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!http.is_running() && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return thread;
}

absl::StatusOr<std::unique_ptr<MetricsHttpServer>> MetricsHttpServer::Start(
    const std::string& address, const MetricsRegistry* registry, const HealthProbes& probes) {
  std::string host;
  int port = 0;
  absl::Status split = SplitHostPort(address, &host, &port);
  if (!split.ok())
    return absl::InvalidArgumentError(absl::StrCat("metrics_address: ", split.message()));

  std::unique_ptr<MetricsHttpServer> server(new MetricsHttpServer());
  server->http_ = std::make_unique<httplib::Server>();
  httplib::Server& http = *server->http_;
  http.Get("/metrics", [registry](const httplib::Request&, httplib::Response& response) {
    response.set_content(registry->RenderText(), "text/plain; version=0.0.4; charset=utf-8");
  });
  RegisterHealthProbes(probes, http);
  server->port_ = BindHttpServer(http, host, port);
  if (server->port_ <= 0) {
    return absl::UnavailableError(absl::StrCat("metrics endpoint: cannot listen on ", address));
  }
  server->thread_ = ListenInBackground(http);
  return server;
}

MetricsHttpServer::~MetricsHttpServer() { Stop(); }

void MetricsHttpServer::Stop() {
  if (http_ != nullptr) http_->stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace bailando::service
