// Stream start-up and audio featurisation.
#include "service/service_context.h"

#include <chrono>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/model/precision.h"
#include "proto/bad_request.h"
#include "service/rpc/status_util.h"
#include "service/rpc/stream_messages.h"
#include "service/rpc/stream_options.h"

namespace bailando::service {
namespace {

// The backend with every entry point behind StatusFromExceptions (status_util.h).
ModelBackend GuardedBackend(ModelBackend backend) {
  ModelBackend guarded;
  guarded.load_model = [load = std::move(backend.load_model)](const std::string& dir,
                                                              const LoadOptions& options) {
    return StatusFromExceptions("loading the model", [&] { return load(dir, options); });
  };
  guarded.make_decoder = [make = std::move(backend.make_decoder)](
                             std::shared_ptr<const DanceModel> model, bool low_latency) {
    return StatusFromExceptions("creating the decoder",
                                [&] { return make(std::move(model), low_latency); });
  };
  guarded.extract_features = [extract = std::move(backend.extract_features)](
                                 absl::Span<const uint8_t> audio, FeatureProfile profile,
                                 const AudioLimits& limits, const ExtractOptions& options) {
    return StatusFromExceptions("the music front end",
                                [&] { return extract(audio, profile, limits, options); });
  };
  if (backend.validate_pcm_format) {
    guarded.validate_pcm_format =
        [validate = std::move(backend.validate_pcm_format)](const PcmFormat& format) {
          return StatusFromExceptions("the live front end", [&] { return validate(format); });
        };
  }
  if (backend.make_live_extractor) {
    guarded.make_live_extractor = [make = std::move(backend.make_live_extractor)](
                                      const PcmFormat& format, const LiveFeatureOptions& options) {
      return StatusFromExceptions("the live front end", [&] { return make(format, options); });
    };
  }
  return guarded;
}

LoadOptions ModelLoadOptions(const ServerConfig& config) {
  LoadOptions options;
  options.intra_op_threads = config.intra_op_threads;
  if (!config.precision.empty()) {
    options.precision = bailando::model::ParsePrecision(config.precision).value();  // Validate()d
  }
  return options;
}

ModelRegistry::Options RegistryOptions(const ServerConfig& config) {
  ModelRegistry::Options options;
  options.default_model = config.default_model;
  options.max_model_bytes = config.max_model_bytes;
  options.name_from_config = config.model_repository.empty();  // --model_dir
  return options;
}

// Versions by state, for the gauge (every state present, 0 included).
std::map<std::string, double> VersionsByState(const ModelRegistry& models) {
  std::map<std::string, double> counts;
  for (ModelVersionState state : {ModelVersionState::kLoading, ModelVersionState::kReady,
                                  ModelVersionState::kFailed, ModelVersionState::kUnloading}) {
    counts[ModelVersionStateName(state)] = 0;
  }
  for (const ModelListing& model : models.List()) {
    for (const ModelVersionListing& version : model.versions) {
      counts[ModelVersionStateName(version.state)] += 1;
    }
  }
  return counts;
}

}  // namespace

ServiceContext::ServiceContext(ServerConfig config, ModelBackend backend)
    : config_(std::move(config)),
      backend_(GuardedBackend(std::move(backend))),
      admission_(Admission::Limits{config_.max_active_streams, config_.max_queued_streams,
                                   config_.max_streams_per_token}),
      input_budget_(config_.max_buffered_bytes),
      watchdog_(CallLimits{config_.options_timeout, config_.idle_timeout,
                           config_.max_stream_duration, config_.max_live_duration,
                           config_.write_stall_timeout}),
      models_(
          RegistryOptions(config_),
          [this, options = ModelLoadOptions(config_)](const std::string& path) {
            return backend_.load_model(path, options);
          },
          &metrics_.registry.AddCounterFamily("bailando_model_load_failures_total",
                                              "Model versions that failed to load, by model.",
                                              "model")),
      scheduler_(config_.scheduler, &admission_, &metrics_),
      featurizers_(config_.featurize_threads) {
  metrics_.registry.AddGaugeFamily("bailando_model_versions",
                                   "Model versions in the repository, by state.", "state",
                                   [this] { return VersionsByState(models_); });
  metrics_.SetStreamGauges([this] { return static_cast<double>(admission_.active()); },
                           [this] { return static_cast<double>(admission_.queued()); });
  metrics_.registry.AddGauge("bailando_buffered_input_bytes",
                             "Input bytes buffered across all calls (max_buffered_bytes).",
                             [this] { return static_cast<double>(input_budget_.used()); });
}

ServiceContext::~ServiceContext() { StopGeneration(); }

absl::StatusOr<ServedModel> ServiceContext::PickModel(absl::string_view selector,
                                                      absl::string_view field) {
  if (!model_loaded()) {
    metrics_.rejections.WithLabel("not_ready").Increment();
    return ModelLoadingStatus();
  }
  absl::StatusOr<ServedModel> served = models_.Pick(selector, field);
  if (served.status().code() == absl::StatusCode::kInvalidArgument) {
    metrics_.rejections.WithLabel("invalid_argument").Increment();
    return rpc::InvalidFieldError(field, served.status().message());  // with its BadRequest
  }
  if (!served.ok()) metrics_.rejections.WithLabel("model_not_served").Increment();
  return served;
}

absl::Status ServiceContext::Authenticate(const grpc::CallbackServerContext& context) {
  absl::Status status = auth_.Check(context);
  if (!status.ok()) metrics_.rejections.WithLabel("unauthenticated").Increment();
  return status;
}

bool ServiceContext::TryAddPendingCall() {
  if (pending_calls_.fetch_add(1) >= config_.max_pending_calls) {
    pending_calls_.fetch_sub(1);
    return false;
  }
  return true;
}

void ServiceContext::RemovePendingCall() { pending_calls_.fetch_sub(1); }

AudioLimits ServiceContext::audio_limits() const {
  AudioLimits limits;
  limits.max_duration_seconds = config_.max_audio_seconds;
  limits.max_input_bytes = config_.max_audio_bytes;
  limits.max_decoded_samples = config_.max_decoded_samples;
  return limits;
}

absl::Status ServiceContext::ModelLoadingStatus() {
  return absl::UnavailableError(
      "the model is still loading; retry in a few seconds (the health service reports SERVING "
      "once it is loaded)");
}

absl::StatusOr<std::shared_ptr<StreamSession>> ServiceContext::StartStream(
    const v1::GenerateOptions& options, bool audio_rpc, absl::Time deadline,
    const std::string& client, OutputSink* sink, std::unique_ptr<LiveFeatureExtractor>* live) {
  if (admission_.draining()) {
    metrics_.rejections.WithLabel("draining").Increment();
    return absl::UnavailableError("server is shutting down; retry on another replica");
  }
  absl::StatusOr<ServedModel> served = PickModel(options.model(), "options.model");
  if (!served.ok()) return served.status();
  const DanceModel& model = *served->model;
  const ModelInfo& info = model.info();
  absl::StatusOr<StreamOptions> resolved = ResolveStreamOptions(
      options, info, config_.max_music_frames, audio_rpc, backend_.validate_pcm_format);
  if (!resolved.ok()) {
    if (resolved.status().code() == absl::StatusCode::kInvalidArgument) {
      metrics_.rejections.WithLabel("invalid_argument").Increment();
    }
    return resolved.status();
  }
  // A live stream's front end, before it takes a slot: its delay goes into the header.
  std::unique_ptr<LiveFeatureExtractor> extractor;
  if (resolved->live()) {
    if (live == nullptr || !backend_.make_live_extractor) {
      return absl::UnimplementedError("INPUT_KIND_PCM: this server has no live front end");
    }
    absl::StatusOr<std::unique_ptr<LiveFeatureExtractor>> made =
        backend_.make_live_extractor(resolved->pcm, LiveFeatureOptions{.music_beats = true});
    if (!made.ok()) return made.status();
    extractor = *std::move(made);
  }
  absl::StatusOr<std::unique_ptr<GenerationSession>> generation =
      model.NewSession(resolved->session);
  if (!generation.ok()) return generation.status();
  absl::StatusOr<std::unique_ptr<StreamingDecoder>> decoder =
      backend_.make_decoder(served->model, resolved->low_latency);
  if (!decoder.ok()) return decoder.status();

  StreamSession::Config session_config;
  session_config.id = next_stream_id_.fetch_add(1);
  session_config.client = client;
  session_config.options = *resolved;
  session_config.model = served->model;
  session_config.header =
      MakeStreamHeader(info, *resolved, resolved->declared_music_frames * info.frames_per_code);
  session_config.header.set_model(served->name);
  session_config.header.set_model_version(served->version);
  session_config.frames_per_code = info.frames_per_code;
  session_config.decode_context_codes = model.decode_context_codes();
  session_config.min_codes_per_chunk = config_.min_codes_per_chunk;
  session_config.outbox_capacity = config_.outbox_messages;
  session_config.max_music_frames = config_.max_music_frames;
  if (extractor != nullptr) {
    session_config.header.set_feature_delay_seconds(extractor->feature_delay_seconds());
    // Music time, not wall time: a client may send faster than real time (a file at speed).
    session_config.max_music_frames =
        static_cast<int64_t>(absl::ToDoubleSeconds(config_.max_live_duration) * kMusicFps);
  }
  session_config.deadline = deadline;
  session_config.skeleton = info.rest_skeleton;
  auto session = std::make_shared<StreamSession>(std::move(session_config), *std::move(generation),
                                                 *std::move(decoder), &metrics_);
  session->AttachSink(sink);  // before Submit: no output notification can be missed
  absl::Status submitted = scheduler_.Submit(session);
  if (!submitted.ok()) {
    session->DetachSink();
    return submitted;
  }
  if (live != nullptr) *live = std::move(extractor);
  return session;
}

void ServiceContext::SubmitAudio(std::shared_ptr<StreamSession> session, std::string audio) {
  featurizers_.Submit([this, session = std::move(session), audio = std::move(audio)] {
    if (!session->ended()) {
      const auto start = std::chrono::steady_clock::now();
      // A stream that ended meanwhile (cancelled, timed out, the server stopping) or passed its
      // deadline stops the extraction at its next stage.
      ExtractOptions options{.music_beats = true, .keep_going = [&session] {
                               if (session->ended())
                                 return absl::CancelledError("the stream ended");
                               if (absl::Now() > session->deadline()) {
                                 return absl::DeadlineExceededError("the client's deadline passed");
                               }
                               return absl::OkStatus();
                             }};
      absl::StatusOr<MusicFeatures> features = backend_.extract_features(
          absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(audio.data()), audio.size()),
          FeatureProfile::k7_5Fps, audio_limits(), options);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!features.ok()) {
        session->Fail(absl::Status(features.status().code(),
                                   absl::StrCat("audio input: ", features.status().message())));
      } else if (features->num_frames <= 0 ||
                 features->features.size() !=
                     static_cast<size_t>(features->num_frames) * kMusicFeatureDim) {
        session->Fail(absl::InternalError(absl::StrCat("audio input: the front end returned ",
                                                       features->features.size(), " values for ",
                                                       features->num_frames, " frames")));
      } else {
        // float64 -> float32: the model reads float32 (as the reference did).
        std::vector<float> frames(features->features.begin(), features->features.end());
        session->SetAudioFeatures(std::move(frames), features->music_beats, seconds);
      }
    }
    Notify(session->id());
    session->NotifySink();
  });
}

void ServiceContext::Notify(uint64_t stream_id) { scheduler_.Notify(stream_id); }

Scheduler::Stats ServiceContext::scheduler_stats() const { return scheduler_.stats(); }

void ServiceContext::StopGeneration() { scheduler_.Stop(); }

}  // namespace bailando::service
