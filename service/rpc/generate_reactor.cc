// Generation reactors: input handling and the one-write-at-a-time output pump.
#include "service/rpc/generate_reactor.h"

#include <chrono>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "service/rpc/status_util.h"
#include "service/rpc/stream_options.h"

namespace bailando::service {
namespace {

// Whether a call the client ended early ended by its deadline. gRPC cancels a call at its
// deadline, usually through the client's own timer, whose cancellation reaches the server as an
// ordinary one (RST_STREAM, the same as a client's cancel) and ahead of the server's copy of the
// deadline: that copy starts when the call's headers are parsed, so it trails the client's by
// the headers' delay. A cancellation seen at most 250 ms before that copy (or after it) counts as
// the deadline; a longer delay (a loaded server) makes it count as a cancellation, which no
// window can rule out without mistaking real cancellations for deadlines. gRPC reports a
// cancelled call twice, in either order: OnCancel, and a write in flight that fails. Both ask
// this, so the order does not decide the result (it did: a failed write always said cancelled).
bool EndedByDeadline(const StreamSession& session) {
  return absl::Now() >= session.deadline() - absl::Milliseconds(250);
}

const std::string& InputName(v1::InputKind kind) { return v1::InputKind_Name(kind); }

double SecondsSince(StreamSession::Clock::time_point start) {
  return std::chrono::duration<double>(StreamSession::Clock::now() - start).count();
}

}  // namespace

// ---- SessionWriterReactor -------------------------------------------------------------------

template <class Base>
void SessionWriterReactor<Base>::AttachSession(std::shared_ptr<StreamSession> session) {
  bool too_late = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    too_late = finished_ || cancelled_;
    if (!too_late) {
      session_ = session;
      PumpLocked();
    }
  }
  if (too_late) {
    session->DetachSink();
    session->Fail(absl::CancelledError("the RPC ended while the stream was starting"));
    service_->Notify(session->id());
  }
}

template <class Base>
void SessionWriterReactor<Base>::StartWatch(bool expects_input) {
  watch_ = service_->watchdog().Watch(expects_input, [this](CallLimit limit, absl::Status status) {
    OnLimitPassed(limit, status);
  });
}

template <class Base>
void SessionWriterReactor<Base>::OnLimitPassed(CallLimit limit, const absl::Status& status) {
  // On the watchdog's thread; OnDone waits for this to return (WatchedCall::End).
  service_->metrics().timeouts.WithLabel(CallLimitName(limit)).Increment();
  FinishWithError(status);
  // A client that does not read blocks the write, and with it Finish: cancelling the call
  // completes the write. (The client then sees CANCELLED; the metric says why.)
  if (limit == CallLimit::kWriteStall) context_->TryCancel();
}

template <class Base>
std::shared_ptr<StreamSession> SessionWriterReactor<Base>::session() {
  std::lock_guard<std::mutex> lock(mu_);
  return session_;
}

template <class Base>
void SessionWriterReactor<Base>::FinishWithError(const absl::Status& status) {
  std::shared_ptr<StreamSession> session;
  {
    std::lock_guard<std::mutex> lock(mu_);
    session = session_;
    if (session == nullptr) {
      if (!error_without_session_) error_without_session_ = status;
      PumpLocked();
      return;
    }
  }
  session->Fail(status);
  service_->Notify(session->id());  // frees its slot
  OnOutputReady();
}

template <class Base>
void SessionWriterReactor<Base>::PumpLocked() {
  if (finished_ || write_in_flight_) return;
  if (session_ == nullptr) {
    if (error_without_session_) {
      finished_ = true;
      Base::Finish(ToGrpcStatus(*error_without_session_));
    } else if (cancelled_) {
      finished_ = true;
      Base::Finish(ToGrpcStatus(absl::CancelledError("cancelled by the client")));
    }
    return;
  }
  absl::Status final_status;
  bool resume = false;
  switch (session_->TakeOutput(&write_buffer_, &final_status, &resume)) {
    case StreamSession::Output::kMessage:
      write_in_flight_ = true;
      if (watch_ != nullptr) watch_->WriteStarted();
      Base::StartWrite(&write_buffer_);
      break;
    case StreamSession::Output::kFinish:
      finished_ = true;
      Base::Finish(ToGrpcStatus(final_status));
      break;
    case StreamSession::Output::kNone:
      break;
  }
  if (resume) service_->Notify(session_->id());  // a paused stream has room again
}

template <class Base>
void SessionWriterReactor<Base>::OnOutputReady() {
  std::lock_guard<std::mutex> lock(mu_);
  PumpLocked();
}

template <class Base>
void SessionWriterReactor<Base>::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  write_in_flight_ = false;
  if (watch_ != nullptr) watch_->WriteDone();
  if (!ok && session_ != nullptr && !session_->ended()) {
    // The client is gone (the write side broke): stop generating for it. (OnCancel counts it.)
    session_->Fail(EndedByDeadline(*session_)
                       ? absl::DeadlineExceededError("the client's deadline passed")
                       : absl::CancelledError("the client disconnected"));
    service_->Notify(session_->id());
  }
  PumpLocked();
}

template <class Base>
void SessionWriterReactor<Base>::OnCancel() {
  std::lock_guard<std::mutex> lock(mu_);
  cancelled_ = true;
  if (session_ != nullptr && !finished_) {
    // A call is also cancelled when its deadline passes (EndedByDeadline).
    if (EndedByDeadline(*session_)) {
      session_->Fail(absl::DeadlineExceededError("the client's deadline passed"));
    } else {
      service_->metrics().cancellations.Increment();
      session_->Fail(absl::CancelledError("cancelled by the client"));
    }
    service_->Notify(session_->id());  // leaves the batch (or the queue) at the next step
  }
  PumpLocked();
}

template <class Base>
void SessionWriterReactor<Base>::OnDone() {
  if (watch_ != nullptr) watch_->End();  // no time-limit callback runs after this
  std::shared_ptr<StreamSession> session;
  {
    std::lock_guard<std::mutex> lock(mu_);
    session = std::move(session_);
  }
  if (session != nullptr) {
    session->DetachSink();
    session->Fail(absl::CancelledError("the RPC ended"));  // no-op if it ended already
    service_->Notify(session->id());
  }
  delete this;
}

template class SessionWriterReactor<
    grpc::ServerBidiReactor<v1::GenerateRequest, v1::GenerateResponse>>;
template class SessionWriterReactor<grpc::ServerWriteReactor<v1::GenerateResponse>>;

// ---- GenerateReactor ------------------------------------------------------------------------

GenerateReactor::GenerateReactor(ServiceContext* service, grpc::CallbackServerContext* context)
    : SessionWriterReactor(service, context) {
  if (absl::Status auth = service->Authenticate(*context); !auth.ok()) {
    FinishWithError(auth);  // before it costs anything
    return;
  }
  if (!service->TryAddPendingCall()) {
    service->metrics().rejections.WithLabel("pending_calls_full").Increment();
    FinishWithError(absl::ResourceExhaustedError(
        absl::StrCat(service->config().max_pending_calls,
                     " calls are already waiting for their options (max_pending_calls)")));
    return;
  }
  pending_ = true;
  StartWatch(/*expects_input=*/true);
  StartRead(&request_);
}

void GenerateReactor::LeavePending() {
  if (!pending_) return;
  pending_ = false;
  service_->RemovePendingCall();
}

void GenerateReactor::OnDone() {
  LeavePending();
  SessionWriterReactor::OnDone();  // deletes this
}

void GenerateReactor::OnReadDone(bool ok) {
  if (watch_ != nullptr) {
    if (ok) {
      watch_->InputArrived(request_.payload_case() == v1::GenerateRequest::kOptions);
    } else {
      watch_->InputClosed();
    }
  }
  if (ok && messages_ == 0) LeavePending();  // the first message decides: options or an error
  if (!ok) {
    // A half-close, or the call was cancelled (a cancelled call's read fails too, possibly before
    // OnCancel runs): only a half-close ends the input.
    if (!context_->IsCancelled()) HandleEndOfInput();
    return;
  }
  ++messages_;
  absl::Status handled = HandleMessage();
  if (!handled.ok()) {
    if (watch_ != nullptr) watch_->InputClosed();
    FinishWithError(handled);  // no further reads: the stream is over
    return;
  }
  StartRead(&request_);
}

absl::Status GenerateReactor::HandleMessage() {
  const ServerConfig& config = service_->config();
  const size_t bytes = request_.ByteSizeLong();
  if (static_cast<int64_t>(bytes) > config.max_message_bytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("message ", messages_, " is ", bytes, " bytes; the limit is ",
                     config.max_message_bytes, " (max_message_bytes): send smaller chunks"));
  }
  // The input is kept (audio until it is decoded, frames until the stream ends), except raw PCM,
  // which is counted while the front end reads it (HandlePcm).
  if (absl::Status budget = buffered_.Add(static_cast<int64_t>(bytes)); !budget.ok()) {
    service_->metrics().rejections.WithLabel("memory_budget").Increment();
    return budget;
  }
  std::shared_ptr<StreamSession> stream = session();
  switch (request_.payload_case()) {
    case v1::GenerateRequest::kOptions: {
      if (stream != nullptr || messages_ > 1) {
        return absl::InvalidArgumentError(absl::StrCat(
            "message ", messages_, " carries options again; they come once, in the first message"));
      }
      const absl::Time deadline = absl::FromChrono(context_->deadline());
      absl::StatusOr<std::shared_ptr<StreamSession>> started =
          service_->StartStream(request_.options(), /*audio_rpc=*/false, deadline,
                                service_->ClientKey(*context_), this, &live_);
      if (!started.ok()) return started.status();
      // A live stream's whole-call limit is max_live_duration (the watchdog learns it now).
      if (live_ != nullptr && watch_ != nullptr) watch_->MarkLive();
      AttachSession(*started);
      return absl::OkStatus();
    }
    case v1::GenerateRequest::kAudio: {
      if (stream == nullptr) {
        return absl::InvalidArgumentError("the first message must carry the options (got audio)");
      }
      if (stream->options().live()) return HandlePcm(*stream, static_cast<int64_t>(bytes));
      if (stream->options().input != v1::INPUT_KIND_AUDIO) {
        return absl::InvalidArgumentError(absl::StrCat("message ", messages_,
                                                       " is audio, but options.input is ",
                                                       InputName(stream->options().input)));
      }
      const std::string& data = request_.audio().data();
      if (static_cast<int64_t>(audio_.size() + data.size()) > config.max_audio_bytes) {
        return absl::InvalidArgumentError(absl::StrCat(
            "the audio input exceeds ", config.max_audio_bytes, " bytes (max_audio_bytes)"));
      }
      audio_.append(data);
      return absl::OkStatus();
    }
    case v1::GenerateRequest::kFeatures: {
      if (stream == nullptr) {
        return absl::InvalidArgumentError(
            "the first message must carry the options (got features)");
      }
      if (stream->options().input != v1::INPUT_KIND_FEATURES) {
        return absl::InvalidArgumentError(absl::StrCat(
            "message ", messages_, " is feature frames, but options.input is ",
            InputName(stream->options().input),
            stream->options().live() ? " (send the samples in AudioChunk messages)" : ""));
      }
      const auto& values = request_.features().values();
      absl::Span<const float> frames(values.data(), static_cast<size_t>(values.size()));
      absl::Status valid = ValidateFeatureFrames(frames, messages_, frames_received_);
      if (valid.ok()) valid = stream->AppendFeatures(frames);
      if (!valid.ok()) return valid;
      frames_received_ += static_cast<int64_t>(frames.size() / kMusicFeatureDim);
      service_->Notify(stream->id());
      return absl::OkStatus();
    }
    case v1::GenerateRequest::PAYLOAD_NOT_SET:
      break;
  }
  return absl::InvalidArgumentError(absl::StrCat("message ", messages_, " has no payload"));
}

absl::Status GenerateReactor::HandlePcm(StreamSession& stream, int64_t message_bytes) {
  const StreamSession::Clock::time_point arrived = StreamSession::Clock::now();
  if (stream.ended()) {  // a limit or a failure ended it: the outcome is decided, skip the DSP
    buffered_.Release(message_bytes);
    return absl::OkStatus();
  }
  const std::string& data = request_.audio().data();
  std::vector<float> frames;
  std::vector<double> beats;
  absl::Status pushed = StatusFromExceptions("the live front end", [&] {
    absl::Status status = live_->PushBytes(
        absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(data.data()), data.size()), &frames);
    if (status.ok()) beats = live_->TakeNewBeats();
    return status;
  });
  const double seconds = SecondsSince(arrived);
  // The chunk is read: the front end keeps at most a partial sample of it (AppendLive counts it).
  buffered_.Release(message_bytes);
  if (!pushed.ok()) {
    return absl::Status(pushed.code(),
                        absl::StrCat("message ", messages_, " (PCM input): ", pushed.message()));
  }
  return AppendLive(stream, frames, std::move(beats), arrived, seconds);
}

absl::Status GenerateReactor::FinishPcm(StreamSession& stream) {
  const StreamSession::Clock::time_point start = StreamSession::Clock::now();
  std::vector<float> frames;
  std::vector<double> beats;
  absl::Status finished = StatusFromExceptions("the live front end", [&] {
    absl::Status status = live_->Finish(&frames);
    if (status.ok()) beats = live_->TakeNewBeats();
    return status;
  });
  const double seconds = SecondsSince(start);
  if (!finished.ok()) {
    // Too few samples is the client's input, as too few feature frames is (INVALID_ARGUMENT).
    const absl::StatusCode code = finished.code() == absl::StatusCode::kFailedPrecondition
                                      ? absl::StatusCode::kInvalidArgument
                                      : finished.code();
    return absl::Status(code, absl::StrCat("PCM input: ", finished.message()));
  }
  return AppendLive(stream, frames, std::move(beats), start, seconds);
}

absl::Status GenerateReactor::AppendLive(StreamSession& stream, const std::vector<float>& frames,
                                         std::vector<double> beats,
                                         StreamSession::Clock::time_point arrived,
                                         double featurize_seconds) {
  StreamSession::LiveInput input;
  input.frames = frames;
  input.beats = std::move(beats);
  input.bpm = live_->bpm();
  input.samples_received = live_->samples_received();
  input.arrived = arrived;
  input.featurize_seconds = featurize_seconds;
  if (absl::Status appended = stream.AppendLiveInput(input); !appended.ok()) return appended;
  service_->Notify(stream.id());
  // What live input keeps (bytes): the partial sample, and the frames the workers have not taken
  // (read now; taken frames are counted until the next chunk re-counts).
  const int64_t held = static_cast<int64_t>(live_->pending_bytes()) + stream.pending_music_bytes();
  if (held > live_held_bytes_) {
    if (absl::Status budget = buffered_.Add(held - live_held_bytes_); !budget.ok()) {
      service_->metrics().rejections.WithLabel("memory_budget").Increment();
      return budget;
    }
  } else {
    buffered_.Release(live_held_bytes_ - held);
  }
  live_held_bytes_ = held;
  return absl::OkStatus();
}

void GenerateReactor::HandleEndOfInput() {
  std::shared_ptr<StreamSession> stream = session();
  if (stream == nullptr) {
    FinishWithError(absl::InvalidArgumentError("the stream ended before its options message"));
    return;
  }
  if (stream->options().live()) {
    if (absl::Status finished = FinishPcm(*stream); !finished.ok()) {
      FinishWithError(finished);
      return;
    }
    live_.reset();  // its windows are no longer needed
    stream->EndOfInput();
    service_->Notify(stream->id());
    return;
  }
  if (stream->options().input == v1::INPUT_KIND_AUDIO) {
    if (audio_.empty()) {
      FinishWithError(absl::InvalidArgumentError("the stream ended without any audio data"));
      return;
    }
    service_->SubmitAudio(stream, std::move(audio_));
    audio_.clear();
    return;
  }
  stream->EndOfInput();
  service_->Notify(stream->id());
}

// ---- GenerateFromAudioReactor ---------------------------------------------------------------

GenerateFromAudioReactor::GenerateFromAudioReactor(ServiceContext* service,
                                                   grpc::CallbackServerContext* context,
                                                   const v1::GenerateFromAudioRequest* request)
    : SessionWriterReactor(service, context) {
  if (absl::Status auth = service->Authenticate(*context); !auth.ok()) {
    FinishWithError(auth);
    return;
  }
  StartWatch(/*expects_input=*/false);
  const ServerConfig& config = service->config();
  if (request->audio().empty()) {
    FinishWithError(absl::InvalidArgumentError("GenerateFromAudio: the request has no audio data"));
    return;
  }
  if (static_cast<int64_t>(request->audio().size()) > config.max_audio_bytes) {
    FinishWithError(absl::InvalidArgumentError(
        absl::StrCat("GenerateFromAudio: ", request->audio().size(), " bytes of audio exceed the ",
                     config.max_audio_bytes, "-byte limit (max_audio_bytes)")));
    return;
  }
  absl::StatusOr<std::shared_ptr<StreamSession>> started = service->StartStream(
      request->options(), /*audio_rpc=*/true, absl::FromChrono(context->deadline()),
      service->ClientKey(*context), this);
  if (!started.ok()) {
    FinishWithError(started.status());
    return;
  }
  std::shared_ptr<StreamSession> stream = *started;
  AttachSession(stream);
  // Twice: the request, and the featurizer's copy.
  if (absl::Status budget = buffered_.Add(2 * static_cast<int64_t>(request->audio().size()));
      !budget.ok()) {
    service->metrics().rejections.WithLabel("memory_budget").Increment();
    FinishWithError(budget);
    return;
  }
  // A copy: the featurizer may still run after this RPC (and its request) is gone.
  service->SubmitAudio(stream, request->audio());
}

}  // namespace bailando::service
