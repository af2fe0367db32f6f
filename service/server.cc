// Server assembly, model loading, drain and shutdown.
#include "service/server.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <system_error>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/common/file_io.h"
#include "service/models/model_repository.h"
#include "service/observability/logging.h"

namespace bailando::service {
namespace {

// Serves gRPC's reflection service on this server or leaves it out. Linking grpc++_reflection
// registers its plugin for every server of the process (a static initialiser), so turning it
// off means taking the plugin out of this builder's list.
class ReflectionOption final : public grpc::ServerBuilderOption {
 public:
  explicit ReflectionOption(bool enabled) : enabled_(enabled) {}
  void UpdateArguments(grpc::ChannelArguments* /*args*/) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    auto reflection = std::make_unique<grpc::reflection::ProtoServerReflectionPlugin>();
    const std::string name = reflection->name();
    plugins->erase(std::remove_if(plugins->begin(), plugins->end(),
                                  [&](const auto& plugin) { return plugin->name() == name; }),
                   plugins->end());
    if (enabled_) plugins->push_back(std::move(reflection));
  }

 private:
  const bool enabled_;
};

// Plaintext, or TLS (mTLS with a client CA) from the config's PEM files.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(
    const ServerConfig& config) {
  if (config.tls_cert_file.empty()) return grpc::InsecureServerCredentials();
  constexpr int64_t kMaxPemBytes = 1 << 20;
  grpc::SslServerCredentialsOptions options;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  absl::StatusOr<std::string> cert = ReadFile(config.tls_cert_file, kMaxPemBytes);
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> key = ReadFile(config.tls_key_file, kMaxPemBytes);
  if (!key.ok()) return key.status();
  pair.cert_chain = *std::move(cert);
  pair.private_key = *std::move(key);
  options.pem_key_cert_pairs.push_back(std::move(pair));
  if (!config.tls_client_ca_file.empty()) {
    absl::StatusOr<std::string> ca = ReadFile(config.tls_client_ca_file, kMaxPemBytes);
    if (!ca.ok()) return ca.status();
    options.pem_root_certs = *std::move(ca);
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

// share/bailando/web beside the running binary's directory: bin/../share/bailando/web, where the
// build tree and `cmake --install` both put the page.
std::string DefaultWebRoot() {
  std::error_code error;
  const std::filesystem::path binary = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return "";
  return (binary.parent_path().parent_path() / "share" / "bailando" / "web").string();
}

HttpGatewayOptions GatewayOptionsFor(const ServerConfig& config) {
  HttpGatewayOptions options;
  options.listen_address = config.http_address;
  options.web_root = config.web_root.empty() ? DefaultWebRoot() : config.web_root;
  options.cors_origin = config.http_cors_origin;
  options.tls_cert_file = config.tls_cert_file;
  options.tls_key_file = config.tls_key_file;
  options.tls_client_ca_file = config.tls_client_ca_file;
  options.threads = config.http_threads;
  // An export request's JSON joints run to about 12 bytes per float: room for the longest dance.
  options.max_body_bytes = std::max(config.max_audio_bytes, config.max_message_bytes) + (1 << 20);
  options.max_audio_bytes = config.max_audio_bytes;
  options.audio_chunk_bytes = std::min<int64_t>(1 << 20, config.max_message_bytes / 2);
  const auto whole_seconds = [](absl::Duration d) {
    return static_cast<int>(std::max<int64_t>(1, absl::ToInt64Seconds(d)));
  };
  options.read_timeout_seconds = whole_seconds(config.idle_timeout);
  options.write_timeout_seconds = whole_seconds(config.write_stall_timeout);
  return options;
}

}  // namespace

absl::StatusOr<std::unique_ptr<DanceServer>> DanceServer::Start(const ServerConfig& config,
                                                                ModelBackend backend) {
  absl::Status valid = config.Validate();
  if (!valid.ok()) return valid;
  std::unique_ptr<DanceServer> server(new DanceServer(config));
  server->context_ = std::make_unique<ServiceContext>(config, backend);
  server->service_ = std::make_unique<DanceServiceImpl>(server->context_.get());
  if (!config.auth_tokens_file.empty()) {
    absl::Status tokens = server->context_->auth().Load(config.auth_tokens_file);
    if (!tokens.ok()) return tokens;
  }
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      ServerCredentialsFor(config);
  if (!credentials.ok()) return credentials.status();

  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  builder.SetOption(std::make_unique<ReflectionOption>(config.reflection));
  builder.AddListeningPort(config.listen_address, *credentials, &server->port_);
  builder.RegisterService(server->service_.get());
  // gRPC's own hard cap sits above ours, so that oversize input gets our INVALID_ARGUMENT with a
  // message instead of a bare RESOURCE_EXHAUSTED.
  const int64_t largest = std::max(config.max_message_bytes, config.max_audio_bytes) + (1 << 20);
  builder.SetMaxReceiveMessageSize(static_cast<int>(std::min<int64_t>(largest, INT32_MAX)));
  // Keepalive pings find dead clients, whose streams are then cancelled and free their slots.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 30000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  server->server_ = builder.BuildAndStart();
  if (server->server_ == nullptr || server->port_ == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", config.listen_address));
  }
  server->SetHealth(false);

  DanceServer* self = server.get();
  server->context_->metrics().SetServingGauge([self] { return self->serving() ? 1.0 : 0.0; });
  if (!config.metrics_address.empty()) {
    absl::StatusOr<std::unique_ptr<MetricsHttpServer>> http = MetricsHttpServer::Start(
        config.metrics_address, &server->context_->metrics().registry, server->Probes());
    if (!http.ok()) return http.status();
    server->metrics_http_ = *std::move(http);
  }
  if (!config.http_address.empty()) {
    // The gateway's calls take the in-process channel into the same service: auth, admission,
    // limits and metrics are the gRPC path's. No receive cap: the service bounds its responses.
    grpc::ChannelArguments arguments;
    arguments.SetMaxReceiveMessageSize(-1);
    HttpGatewayOptions options = GatewayOptionsFor(config);
    options.probes = server->Probes();
    if (!config.web_root.empty() && !std::filesystem::is_directory(config.web_root)) {
      return absl::InvalidArgumentError(
          absl::StrCat("web_root: '", config.web_root, "' is not a directory"));
    }
    absl::StatusOr<std::unique_ptr<HttpGateway>> gateway =
        HttpGateway::Start(options, server->server_->InProcessChannel(arguments));
    if (!gateway.ok()) return gateway.status();
    server->http_gateway_ = *std::move(gateway);
  }
  server->model_thread_ = std::thread([self] { self->ManageModels(); });
  return server;
}

DanceServer::~DanceServer() { Shutdown(); }

int DanceServer::metrics_port() const { return metrics_http_ ? metrics_http_->port() : 0; }

std::string DanceServer::ModelHealthName(const std::string& model) {
  return absl::StrCat(v1::DanceService::service_full_name(), "/", model);
}

void DanceServer::SetHealth(bool serving) {
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  if (health == nullptr) return;
  health->SetServingStatus(serving);  // the server as a whole ("")
  health->SetServingStatus(v1::DanceService::service_full_name(), serving);
  // Per model: SERVING while it has a READY version; a model that left the repository stays
  // known, NOT_SERVING.
  const std::vector<std::string> ready = context_->models().ready_models();
  for (const ModelListing& model : context_->models().List())
    model_health_names_.insert(model.name);
  for (const std::string& name : model_health_names_) {
    const bool model_ready = std::find(ready.begin(), ready.end(), name) != ready.end();
    health->SetServingStatus(ModelHealthName(name), serving && model_ready);
  }
}

absl::Status DanceServer::UpdateModels() {
  std::vector<ModelVersionDir> found;
  if (config_.model_repository.empty()) {
    found.push_back(SingleModelVersion(
        config_.model_dir, std::filesystem::path(config_.model_dir).filename().string()));
  } else {
    absl::StatusOr<std::vector<ModelVersionDir>> scanned =
        ScanModelRepository(config_.model_repository);
    if (!scanned.ok()) {
      LogError(absl::StrCat("model repository not read (what serves stays): ",
                            scanned.status().ToString()));
      return scanned.status();
    }
    found = *std::move(scanned);
  }
  context_->models().Update(found);
  return absl::OkStatus();
}

absl::Status DanceServer::LoadFirstModels() {
  if (absl::Status read = UpdateModels(); !read.ok()) return read;
  ModelRegistry& models = context_->models();
  if (!models.ready()) {
    if (!models.first_failure().ok()) return models.first_failure();
    return absl::NotFoundError(absl::StrCat("the model repository ", config_.model_repository,
                                            " has no version folder (<name>/<version>/)"));
  }
  return models.FixDefaultModel();
}

void DanceServer::ManageModels() {
  const absl::Status first = LoadFirstModels();
  std::unique_lock<std::mutex> lock(mu_);
  load_status_ = first;
  if (!first.ok()) LogError(absl::StrCat("no model to serve: ", first.ToString()));
  if (!shut_down_) SetHealth(first.ok() && !draining_);
  loaded_cv_.notify_all();
  // --model_dir is loaded once; a repository is re-read on SIGHUP and every poll interval.
  if (!first.ok() || config_.model_repository.empty()) return;
  const absl::Duration poll = config_.model_poll_interval;
  while (true) {
    const auto woken = [&] { return reload_requested_ || shut_down_; };
    if (poll > absl::ZeroDuration()) {
      reload_cv_.wait_for(lock, absl::ToChronoNanoseconds(poll), woken);
    } else {
      reload_cv_.wait(lock, woken);
    }
    if (shut_down_) return;
    reload_requested_ = false;
    lock.unlock();
    UpdateModels().IgnoreError();  // logged; what serves stays
    lock.lock();
    if (!shut_down_) SetHealth(context_->model_loaded() && !draining_);
  }
}

void DanceServer::RequestModelReload() {
  std::lock_guard<std::mutex> lock(mu_);
  reload_requested_ = true;
  reload_cv_.notify_all();
}

absl::Status DanceServer::WaitForModel(absl::Duration timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  const absl::Duration bounded = std::min(timeout, absl::Hours(24 * 365));
  if (!loaded_cv_.wait_for(lock, absl::ToChronoNanoseconds(bounded),
                           [&] { return load_status_.has_value(); })) {
    return absl::DeadlineExceededError("the model is still loading");
  }
  return *load_status_;
}

std::string DanceServer::NotReadyReason() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (shut_down_) return "the server has stopped";
  if (draining_) return "draining: the server is shutting down; new streams go to other replicas";
  if (context_->model_loaded()) return "";
  if (load_status_.has_value() && !load_status_->ok()) {
    return absl::StrCat("no model could be loaded: ", load_status_->message());
  }
  return "the model is still loading";
}

HealthProbes DanceServer::Probes() {
  HealthProbes probes;
  probes.not_ready_reason = [this] { return NotReadyReason(); };
  // The locks every stream takes: admission's and the scheduler's (a worker holds the latter only
  // between steps). A deadlock there hangs /livez, and the prober's timeout fails it.
  probes.check_alive = [this] {
    context_->admission().active();
    context_->scheduler_stats();
  };
  return probes;
}

bool DanceServer::Drain() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (shut_down_) return true;
    draining_ = true;
    SetHealth(false);
  }
  Admission& admission = context_->admission();
  admission.StartDraining();
  LogInfo(absl::StrCat("draining: ", admission.active(), " active and ", admission.queued(),
                       " queued streams, up to ", absl::FormatDuration(config_.drain_timeout)));
  const absl::Time give_up = absl::Now() + config_.drain_timeout;
  const bool generated = admission.WaitUntilIdle(config_.drain_timeout);
  // Streams that finished generating may still be writing to slow readers: the gRPC server gets
  // the rest of the drain time before it cancels them.
  server_->Shutdown(absl::ToChronoTime(std::max(give_up, absl::Now())));
  const bool all_done = generated && absl::Now() <= give_up;
  LogInfo(all_done ? "drained: every stream finished"
                   : "drain timeout: remaining streams were cancelled");
  Shutdown();
  return all_done;
}

void DanceServer::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (shut_down_) return;
    shut_down_ = true;
    reload_cv_.notify_all();  // the model thread ends (after a load in progress)
  }
  // A Start() that failed (bad TLS or token files, an address it cannot bind) has no server.
  if (server_ != nullptr) {
    SetHealth(false);
    server_->Shutdown(std::chrono::system_clock::now());  // cancels what is still running
  }
  // The gateway's streams ended with the calls the gRPC server just cancelled.
  if (http_gateway_ != nullptr) http_gateway_->Stop();
  context_->StopGeneration();
  if (metrics_http_ != nullptr) metrics_http_->Stop();
  if (model_thread_.joinable()) model_thread_.join();
}

}  // namespace bailando::service
