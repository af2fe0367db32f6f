// gRPC callback reactors of the generation RPCs. They never block: input is appended to the
// stream's session (or handed to the featurizer pool), output is written one message at a time
// as workers produce it, and the RPC is finished with the session's final status.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "bailando/v1/dance.grpc.pb.h"
#include "service/scheduling/session.h"
#include "service/service_context.h"

namespace bailando::service {

// The output half shared by both RPCs. `Base` is grpc::ServerBidiReactor<Req, GenerateResponse>
// or grpc::ServerWriteReactor<GenerateResponse>. Lock order: session sink lock -> mu_ ->
// (session, scheduler) locks.
template <class Base>
class SessionWriterReactor : public Base, public OutputSink {
 public:
  void OnOutputReady() override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 protected:
  SessionWriterReactor(ServiceContext* service, grpc::CallbackServerContext* context)
      : service_(service), context_(context), buffered_(&service->input_budget()) {}
  ~SessionWriterReactor() override = default;

  // Puts the call under the time limits (CallWatchdog); once, from the constructor.
  void StartWatch(bool expects_input);

  // Adopts the stream's session (unless the RPC already ended, in which case it is failed).
  void AttachSession(std::shared_ptr<StreamSession> session);
  // Ends the RPC with `status`: through the session if there is one, else directly.
  void FinishWithError(const absl::Status& status);
  std::shared_ptr<StreamSession> session();

  ServiceContext* const service_;
  grpc::CallbackServerContext* const context_;
  std::shared_ptr<WatchedCall> watch_;  // set by StartWatch before any callback can run
  MemoryBudget::Share buffered_;        // this call's input bytes, released with the reactor

 private:
  void PumpLocked();  // requires mu_
  void OnLimitPassed(CallLimit limit, const absl::Status& status);

  std::mutex mu_;
  std::shared_ptr<StreamSession> session_;
  std::optional<absl::Status> error_without_session_;
  v1::GenerateResponse write_buffer_;  // the one outstanding write
  bool write_in_flight_ = false;
  bool finished_ = false;
  bool cancelled_ = false;
};

// Generate: options, then audio chunks (a file, or raw PCM) or feature frames, then half-close.
class GenerateReactor final
    : public SessionWriterReactor<
          grpc::ServerBidiReactor<v1::GenerateRequest, v1::GenerateResponse>> {
 public:
  GenerateReactor(ServiceContext* service, grpc::CallbackServerContext* context);
  void OnReadDone(bool ok) override;
  void OnDone() override;

 private:
  absl::Status HandleMessage();
  void HandleEndOfInput();
  void LeavePending();  // the call is no longer waiting for its options
  // INPUT_KIND_PCM: one AudioChunk through the live front end (its `message_bytes` were counted
  // in the input budget on arrival and are released here), and the half-close.
  absl::Status HandlePcm(StreamSession& stream, int64_t message_bytes);
  absl::Status FinishPcm(StreamSession& stream);
  // Hands what the front end made (frames, new beats) to the session and re-counts what stays
  // buffered: the front end's partial sample and the frames no worker has taken yet.
  absl::Status AppendLive(StreamSession& stream, const std::vector<float>& frames,
                          std::vector<double> beats, StreamSession::Clock::time_point arrived,
                          double featurize_seconds);

  v1::GenerateRequest request_;
  bool pending_ = false;  // counted in ServiceContext's pending calls
  int64_t messages_ = 0;
  int64_t frames_received_ = 0;
  std::string audio_;  // audio input collects the whole file (features are global)
  // PCM input: featurised as it arrives (created with the stream, from its options).
  std::unique_ptr<LiveFeatureExtractor> live_;
  int64_t live_held_bytes_ = 0;  // counted in buffered_ for what live input keeps
};

// GenerateFromAudio: one request with the whole file.
class GenerateFromAudioReactor final
    : public SessionWriterReactor<grpc::ServerWriteReactor<v1::GenerateResponse>> {
 public:
  GenerateFromAudioReactor(ServiceContext* service, grpc::CallbackServerContext* context,
                           const v1::GenerateFromAudioRequest* request);
};

}  // namespace bailando::service
