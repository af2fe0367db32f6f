// The bailando gRPC server: DanceService + grpc.health.v1 + reflection on one port, metrics on
// another, the HTTP/JSON gateway and web page on a third (optional), the model loaded in the
// background (health NOT_SERVING until then) and re-read while serving, graceful drain.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "service/config/server_config.h"
#include "service/http/http_gateway.h"
#include "service/http/metrics_http.h"
#include "service/model_backend.h"
#include "service/rpc/dance_service.h"
#include "service/service_context.h"

namespace bailando::service {

class DanceServer {
 public:
  // Validates the config, starts listening and starts loading the model. Errors: the config's
  // INVALID_ARGUMENT, or UNAVAILABLE when an address cannot be bound.
  static absl::StatusOr<std::unique_ptr<DanceServer>> Start(const ServerConfig& config,
                                                            ModelBackend backend);
  ~DanceServer();  // Shutdown()
  DanceServer(const DanceServer&) = delete;
  DanceServer& operator=(const DanceServer&) = delete;

  int port() const { return port_; }  // the bound gRPC port
  int metrics_port() const;           // 0 without a metrics endpoint
  // The HTTP/JSON gateway and web page; null without --http_listen.
  const HttpGateway* http_gateway() const { return http_gateway_.get(); }
  // OK once the model is loaded, the load error if it failed, DEADLINE_EXCEEDED on timeout.
  absl::Status WaitForModel(absl::Duration timeout);
  // Ready: a model is loaded (ServiceContext::model_loaded) and the server is not draining.
  bool serving() const { return NotReadyReason().empty(); }
  // Why no stream can start now (loading, the load failed, draining, stopped); empty = ready.
  // /readyz says it; gRPC health is NOT_SERVING for the same reasons.
  std::string NotReadyReason() const;

  // Graceful stop: health NOT_SERVING, new streams UNAVAILABLE, in-flight streams get up to
  // drain_timeout to finish (and their clients to read them), then Shutdown(). True if every
  // stream finished in time.
  bool Drain();
  // Immediate stop: in-flight streams are cancelled. Idempotent.
  void Shutdown();

  ServiceContext& context() { return *context_; }
  // Re-reads --auth_tokens_file (SIGHUP); on error the tokens in use stay.
  absl::Status ReloadTokens() { return context_->auth().Reload(); }
  // Re-reads --model_repository soon, on the model thread (SIGHUP); returns at once.
  void RequestModelReload();
  // The gRPC health service name of one model: "bailando.v1.DanceService/<name>", SERVING while
  // the model has a READY version and the server is serving.
  static std::string ModelHealthName(const std::string& model);

 private:
  explicit DanceServer(const ServerConfig& config) : config_(config) {}
  void SetHealth(bool serving);
  // What /livez, /readyz and /healthz answer on the metrics and gateway ports.
  HealthProbes Probes();
  // The model thread: the first load (WaitForModel's status), then the repository's re-reads
  // (every model_poll_interval, and on RequestModelReload) until Shutdown.
  void ManageModels();
  absl::Status LoadFirstModels();
  // Reads the repository (or --model_dir) into the registry; the read's error otherwise.
  absl::Status UpdateModels();

  const ServerConfig config_;
  std::unique_ptr<ServiceContext> context_;
  std::unique_ptr<DanceServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<MetricsHttpServer> metrics_http_;
  std::unique_ptr<HttpGateway> http_gateway_;
  int port_ = 0;

  mutable std::mutex mu_;
  std::condition_variable loaded_cv_;
  std::optional<absl::Status> load_status_;  // set when loading ends
  bool draining_ = false;
  bool shut_down_ = false;
  std::condition_variable reload_cv_;
  bool reload_requested_ = false;
  std::set<std::string> model_health_names_;  // every model health has been told about
  std::thread model_thread_;
};

}  // namespace bailando::service
