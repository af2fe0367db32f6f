// What every RPC handler shares: configuration, the served models and the scheduler, admission,
// the featurizer pool, metrics. Starts generation streams (options -> StreamSession).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "bailando/v1/dance.pb.h"
#include "service/config/server_config.h"
#include "service/model_backend.h"
#include "service/models/model_registry.h"
#include "service/observability/service_metrics.h"
#include "service/rpc/auth.h"
#include "service/rpc/call_watchdog.h"
#include "service/scheduling/admission.h"
#include "service/scheduling/memory_budget.h"
#include "service/scheduling/scheduler.h"
#include "service/scheduling/session.h"
#include "service/scheduling/work_queue.h"

namespace bailando::service {

class ServiceContext {
 public:
  ServiceContext(ServerConfig config, ModelBackend backend);
  ~ServiceContext();  // StopGeneration()
  ServiceContext(const ServiceContext&) = delete;
  ServiceContext& operator=(const ServiceContext&) = delete;

  // What a call that needs the model gets while it loads: UNAVAILABLE ("retry soon"; the HTTP
  // gateway answers 503 with Retry-After), saying to retry.
  static absl::Status ModelLoadingStatus();

  // The served models and their versions (--model_dir: one; --model_repository: its folders).
  // The server's model thread loads them (ModelRegistry::Update).
  ModelRegistry& models() { return models_; }
  const ModelRegistry& models() const { return models_; }
  // The version a call takes for GenerateOptions.model / GetModelInfoRequest.model = `selector`
  // (`field` names it): ModelRegistry::Pick, with ModelLoadingStatus() before any model is
  // ready, counting a refusal in bailando_rejections_total.
  absl::StatusOr<ServedModel> PickModel(absl::string_view selector, absl::string_view field);
  // Some model version is READY: a stream can start (readiness).
  bool model_loaded() const { return models_.ready(); }

  // Options -> an admitted stream of `client` (ClientKey(): the per-token limit) whose output
  // goes to `sink`. INVALID_ARGUMENT (bad options), UNAVAILABLE (model loading, draining),
  // RESOURCE_EXHAUSTED (full, or the client at max_streams_per_token).
  // A live (PCM) stream also gets its front end in `*live` (which must then not be null); its
  // header (sent at once) carries the front end's delay.
  absl::StatusOr<std::shared_ptr<StreamSession>> StartStream(
      const v1::GenerateOptions& options, bool audio_rpc, absl::Time deadline,
      const std::string& client, OutputSink* sink,
      std::unique_ptr<LiveFeatureExtractor>* live = nullptr);
  // The audio input is complete: decode + featurise on the featurizer pool, then generate.
  void SubmitAudio(std::shared_ptr<StreamSession> session, std::string audio);
  // Forwards to the scheduler.
  void Notify(uint64_t stream_id);
  // Where the streams are.
  Scheduler::Stats scheduler_stats() const;
  // Stops the scheduler: remaining streams end with UNAVAILABLE. Idempotent.
  void StopGeneration();

  const ServerConfig& config() const { return config_; }
  const ModelBackend& backend() const { return backend_; }
  ServiceMetrics& metrics() { return metrics_; }
  Admission& admission() { return admission_; }
  WorkQueue& featurizers() { return featurizers_; }
  AudioLimits audio_limits() const;
  CallWatchdog& watchdog() { return watchdog_; }
  TokenAuthenticator& auth() { return auth_; }
  // auth().Check(), counting a refusal in bailando_rejections_total{reason="unauthenticated"}.
  absl::Status Authenticate(const grpc::CallbackServerContext& context);
  // Whose call it is (auth().ClientKey()): its bearer token, or the anonymous client.
  std::string ClientKey(const grpc::CallbackServerContext& context) const {
    return auth_.ClientKey(context);
  }
  MemoryBudget& input_budget() { return input_budget_; }
  // Calls that have not sent their options (max_pending_calls): false when full.
  bool TryAddPendingCall();
  void RemovePendingCall();
  int pending_calls() const { return pending_calls_.load(); }

 private:
  const ServerConfig config_;
  const ModelBackend backend_;
  ServiceMetrics metrics_;
  Admission admission_;
  std::atomic<uint64_t> next_stream_id_{1};
  std::atomic<int> pending_calls_{0};
  MemoryBudget input_budget_;
  TokenAuthenticator auth_;
  CallWatchdog watchdog_;

  ModelRegistry models_;
  // One worker pool for every model version (each stream steps with its own model).
  Scheduler scheduler_;
  // Destroyed first: its queued jobs may still call into the scheduler.
  WorkQueue featurizers_;
};

}  // namespace bailando::service
