// bailando.v1.DanceService: RPC entry points.
#include "service/rpc/dance_service.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/model/precision.h"
#include "service/rpc/export_dance.h"
#include "service/rpc/generate_reactor.h"
#include "service/rpc/status_util.h"
#include "service/rpc/stream_messages.h"

namespace bailando::service {

const char* ServerVersion() { return "bailando-server 0.2.0 (bailando.v1)"; }

namespace {

// Finishes a unary call with `status` and returns its reactor (the early exit of a handler).
grpc::ServerUnaryReactor* FinishWith(grpc::ServerUnaryReactor* reactor,
                                     const absl::Status& status) {
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

v1::ModelVersionState ModelVersionStateToProto(ModelVersionState state) {
  switch (state) {
    case ModelVersionState::kLoading:
      return v1::MODEL_VERSION_STATE_LOADING;
    case ModelVersionState::kReady:
      return v1::MODEL_VERSION_STATE_READY;
    case ModelVersionState::kFailed:
      return v1::MODEL_VERSION_STATE_FAILED;
    case ModelVersionState::kUnloading:
      return v1::MODEL_VERSION_STATE_UNLOADING;
  }
  return v1::MODEL_VERSION_STATE_UNSPECIFIED;
}

}  // namespace

grpc::ServerBidiReactor<v1::GenerateRequest, v1::GenerateResponse>* DanceServiceImpl::Generate(
    grpc::CallbackServerContext* context) {
  return new GenerateReactor(context_, context);
}

grpc::ServerWriteReactor<v1::GenerateResponse>* DanceServiceImpl::GenerateFromAudio(
    grpc::CallbackServerContext* context, const v1::GenerateFromAudioRequest* request) {
  return new GenerateFromAudioReactor(context_, context, request);
}

grpc::ServerUnaryReactor* DanceServiceImpl::ExtractFeatures(
    grpc::CallbackServerContext* context, const v1::ExtractFeaturesRequest* request,
    v1::ExtractFeaturesResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const absl::Status auth = context_->Authenticate(*context);
  if (!auth.ok()) return FinishWith(reactor, auth);
  const ServerConfig& config = context_->config();
  const auto reject = [&](const absl::Status& status) { return FinishWith(reactor, status); };
  if (context_->admission().draining()) {
    context_->metrics().rejections.WithLabel("draining").Increment();
    return reject(absl::UnavailableError("server is shutting down; retry on another replica"));
  }
  if (request->audio().empty()) {
    context_->metrics().rejections.WithLabel("invalid_argument").Increment();
    return reject(absl::InvalidArgumentError("ExtractFeatures: the request has no audio data"));
  }
  if (static_cast<int64_t>(request->audio().size()) > config.max_audio_bytes) {
    context_->metrics().rejections.WithLabel("invalid_argument").Increment();
    return reject(absl::InvalidArgumentError(
        absl::StrCat("ExtractFeatures: ", request->audio().size(), " bytes of audio exceed the ",
                     config.max_audio_bytes, "-byte limit (max_audio_bytes)")));
  }
  FeatureProfile profile = FeatureProfile::k7_5Fps;
  switch (request->profile()) {
    case v1::FEATURE_PROFILE_UNSPECIFIED:
    case v1::FEATURE_PROFILE_7_5_FPS:
      break;
    case v1::FEATURE_PROFILE_60_FPS:
      profile = FeatureProfile::k60Fps;
      break;
    default:
      context_->metrics().rejections.WithLabel("invalid_argument").Increment();
      return reject(absl::InvalidArgumentError(absl::StrCat(
          "ExtractFeatures: profile = ", request->profile(), " is not a FeatureProfile")));
  }
  auto buffered = std::make_shared<MemoryBudget::Share>(&context_->input_budget());
  if (absl::Status budget = buffered->Add(static_cast<int64_t>(request->audio().size()));
      !budget.ok()) {
    context_->metrics().rejections.WithLabel("memory_budget").Increment();
    return reject(budget);
  }
  // The request, response and context live until Finish, which only the job calls. The job holds
  // the ServiceContext, not `this`: the featurizer pool belongs to the context and is joined when
  // the context goes, after this service object (found by ThreadSanitizer).
  ServiceContext* const service = context_;
  const auto job = [service, context, request, response, reactor, profile, buffered] {
    if (context->IsCancelled()) {
      reactor->Finish(ToGrpcStatus(absl::CancelledError("cancelled before extraction started")));
      return;
    }
    const std::string& audio = request->audio();
    // A cancelled call (a disconnect, the drain's final Shutdown) or a passed deadline stops the
    // extraction at its next stage instead of holding the featurizer thread.
    const absl::Time deadline = absl::FromChrono(context->deadline());
    ExtractOptions options{.music_beats = true, .keep_going = [context, deadline] {
                             if (context->IsCancelled()) {
                               return absl::CancelledError("the call was cancelled");
                             }
                             if (absl::Now() > deadline) {
                               return absl::DeadlineExceededError("the client's deadline passed");
                             }
                             return absl::OkStatus();
                           }};
    absl::StatusOr<MusicFeatures> features = service->backend().extract_features(
        absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(audio.data()), audio.size()), profile,
        service->audio_limits(), options);
    if (!features.ok()) {
      reactor->Finish(ToGrpcStatus(
          absl::Status(features.status().code(),
                       absl::StrCat("ExtractFeatures: ", features.status().message()))));
      return;
    }
    // Not ProfileFps(): the service links no DSP code.
    const double fps = profile == FeatureProfile::k60Fps ? kDanceFps : kMusicFps;
    response->set_fps(fps);
    response->set_num_frames(features->num_frames);
    response->set_feature_dim(kMusicFeatureDim);
    response->mutable_features()->Add(features->features.begin(), features->features.end());
    for (int64_t frame : features->beat_frames) {
      response->add_beat_frames(frame);
      response->add_beat_times_seconds(static_cast<double>(frame) / fps);
    }
    response->set_bpm(features->bpm);
    response->set_tuning(features->tuning);
    response->mutable_music_beat_times_seconds()->Add(features->music_beats.seconds.begin(),
                                                      features->music_beats.seconds.end());
    response->set_music_bpm(features->music_beats.bpm);
    reactor->Finish(grpc::Status::OK);
  };
  const size_t max_pending =
      static_cast<size_t>(config.max_queued_streams + config.featurize_threads);
  if (!context_->featurizers().TrySubmit(job, max_pending)) {
    context_->metrics().rejections.WithLabel("queue_full").Increment();
    return reject(absl::ResourceExhaustedError(
        absl::StrCat("ExtractFeatures: ", max_pending, " extractions are already waiting")));
  }
  return reactor;
}

grpc::ServerUnaryReactor* DanceServiceImpl::GetModelInfo(grpc::CallbackServerContext* context,
                                                         const v1::GetModelInfoRequest* request,
                                                         v1::GetModelInfoResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const absl::Status auth = context_->Authenticate(*context);
  if (!auth.ok()) return FinishWith(reactor, auth);
  absl::StatusOr<ServedModel> served = context_->PickModel(request->model(), "model");
  if (!served.ok()) return FinishWith(reactor, served.status());
  const DanceModel* model = served->model.get();
  const ModelInfo& info = model->info();
  response->set_name(served->name);
  response->set_model_version(served->version);
  response->set_config_json(info.config_json);
  response->set_codebook_size_up(info.codebook_size_up);
  response->set_codebook_size_down(info.codebook_size_down);
  response->set_block_size(info.block_size);
  response->set_frames_per_code(info.frames_per_code);
  response->set_default_start_code_up(info.default_start_up);
  response->set_default_start_code_down(info.default_start_down);
  response->set_num_parameters(info.num_parameters);
  response->set_has_critic(info.has_critic);
  response->set_decode_context_codes(model->decode_context_codes());
  response->set_server_version(ServerVersion());
  response->set_feature_dim(kMusicFeatureDim);
  response->set_music_fps(kMusicFps);
  response->set_fps(kDanceFps);
  for (const char* name : kSmplJointNames) response->add_joint_names(name);
  FillSkeleton(info.rest_skeleton, response->mutable_skeleton());
  response->set_precision(bailando::model::PrecisionName(info.precision));
  response->set_precision_fallback_reason(info.precision_fallback_reason);
  const ServerConfig& config = context_->config();
  v1::ServerLimits* limits = response->mutable_limits();
  limits->set_max_message_bytes(config.max_message_bytes);
  limits->set_max_audio_bytes(config.max_audio_bytes);
  limits->set_max_audio_seconds(config.max_audio_seconds);
  limits->set_max_music_frames(config.max_music_frames);
  limits->set_max_active_streams(config.max_active_streams);
  limits->set_max_queued_streams(config.max_queued_streams);
  limits->set_max_streams_per_token(config.max_streams_per_token);
  limits->set_max_decoded_samples(config.max_decoded_samples);
  limits->set_max_buffered_bytes(config.max_buffered_bytes);
  limits->set_max_live_seconds(absl::ToDoubleSeconds(config.max_live_duration));
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* DanceServiceImpl::ListModels(grpc::CallbackServerContext* context,
                                                       const v1::ListModelsRequest* /*request*/,
                                                       v1::ListModelsResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const absl::Status auth = context_->Authenticate(*context);
  if (!auth.ok()) return FinishWith(reactor, auth);
  for (const ModelListing& model : context_->models().List()) {
    v1::ModelStatus* out = response->add_models();
    out->set_name(model.name);
    for (const ModelVersionListing& version : model.versions) {
      v1::ModelVersionStatus* v = out->add_versions();
      v->set_version(version.version);
      v->set_state(ModelVersionStateToProto(version.state));
      v->set_failure_reason(version.failure_reason);
      v->set_precision(version.precision);
      v->set_memory_bytes(version.memory_bytes);
    }
  }
  response->set_default_model(context_->models().default_model());
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* DanceServiceImpl::ExportDance(grpc::CallbackServerContext* context,
                                                        const v1::ExportDanceRequest* request,
                                                        v1::ExportDanceResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const absl::Status auth = context_->Authenticate(*context);
  if (!auth.ok()) return FinishWith(reactor, auth);
  const ServerConfig& config = context_->config();
  const auto reject = [&](const absl::Status& status, const char* reason) {
    context_->metrics().rejections.WithLabel(reason).Increment();
    return FinishWith(reactor, status);
  };
  if (context_->admission().draining()) {
    return reject(absl::UnavailableError("server is shutting down; retry on another replica"),
                  "draining");
  }
  // The default model's newest READY version decodes codes and gives the skeleton.
  absl::StatusOr<ServedModel> served = context_->PickModel("", "model");
  if (!served.ok()) return FinishWith(reactor, served.status());  // counted by PickModel
  std::shared_ptr<const DanceModel> model = served->model;
  // The longest dance the server would generate.
  const int64_t max_frames = config.max_music_frames * kFramesPerCode;
  absl::Status valid = ValidateExportRequest(*request, model->info(), max_frames);
  if (!valid.ok()) return reject(valid, "invalid_argument");
  auto buffered = std::make_shared<MemoryBudget::Share>(&context_->input_budget());
  if (absl::Status budget = buffered->Add(static_cast<int64_t>(request->ByteSizeLong()));
      !budget.ok()) {
    return reject(budget, "memory_budget");
  }
  // Decoding and inverse kinematics are CPU work: the featurizer pool runs them, as it runs
  // ExtractFeatures, with the same bound on waiting jobs.
  const auto job = [context, request, response, reactor, model, buffered] {
    if (context->IsCancelled()) {
      reactor->Finish(ToGrpcStatus(absl::CancelledError("cancelled before the export started")));
      return;
    }
    absl::StatusOr<v1::ExportDanceResponse> exported = StatusFromExceptions(
        "ExportDance", [&] { return bailando::service::ExportDance(*model, *request); });
    if (!exported.ok()) {
      reactor->Finish(ToGrpcStatus(exported.status()));
      return;
    }
    *response = *std::move(exported);
    reactor->Finish(grpc::Status::OK);
  };
  const size_t max_pending =
      static_cast<size_t>(config.max_queued_streams + config.featurize_threads);
  if (!context_->featurizers().TrySubmit(job, max_pending)) {
    return reject(absl::ResourceExhaustedError(absl::StrCat(
                      "ExportDance: ", max_pending, " feature or export jobs are already waiting")),
                  "queue_full");
  }
  return reactor;
}

}  // namespace bailando::service
