// What every RPC handler shares: configuration, the loaded model and its scheduler, admission,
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

  // Installs the loaded model and starts the scheduler; once only. Until then streams get
  // ModelLoadingStatus().
  void SetModel(std::shared_ptr<DanceModel> model);
  // Null while loading.
  std::shared_ptr<const DanceModel> model() const;
  bool model_loaded() const { return scheduler_.load(std::memory_order_acquire) != nullptr; }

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
  // Forwards to the scheduler (no-op before the model is loaded).
  void Notify(uint64_t stream_id);
  // Where the streams are (all zero before the model is loaded).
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
  MemoryBudget& input_budget() { return input_budget_; }
  // Calls that have not sent their options (max_pending_calls): false when full.
  bool TryAddPendingCall();
  void RemovePendingCall();
  int pending_calls() const { return pending_calls_.load(); }
  // Whose call it is (auth().ClientKey()): its bearer token, or the anonymous client.
  std::string ClientKey(const grpc::CallbackServerContext& context) const {
    return auth_.ClientKey(context);
  }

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

  std::shared_ptr<DanceModel> model_;  // written once, before scheduler_ is published
  std::unique_ptr<Scheduler> scheduler_owner_;
  std::atomic<Scheduler*> scheduler_{nullptr};
  // Destroyed first: its queued jobs may still call into the scheduler.
  WorkQueue featurizers_;
};

}  // namespace bailando::service
