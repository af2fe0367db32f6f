// bailando-client: argument parsing (CLI11), input loading (files, live PCM from a decoded file or
// from stdin), streaming to .npy, summary and live latency, exit codes (client/exit_codes.h).
#include "client/client_cli.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>

#include "CLI/CLI.hpp"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/dance_client.h"
#include "client/exit_codes.h"
#include "core/audio/live_features.h"
#include "core/audio/music_features.h"
#include "core/common/constants.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/common/npy_stream_writer.h"
#include "core/common/status_macros.h"
#include "core/motion/dance_file.h"
#include "core/motion/foot_contacts.h"
#include "core/motion/motion_cleanup.h"
#include "proto/bad_request.h"

namespace bailando::client {

int RemoteExitCode(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return kExitOk;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kFailedPrecondition:
      return kExitRejected;
    case absl::StatusCode::kUnavailable:
      return kExitUnavailable;
    case absl::StatusCode::kResourceExhausted:
      return kExitOverloaded;
    case absl::StatusCode::kDeadlineExceeded:
      return kExitDeadline;
    case absl::StatusCode::kCancelled:
      return kExitCancelled;
    default:
      return kExitFailure;
  }
}

namespace {

// A --cleanup name (CLI11 checked it against motion::MotionCleanupNames) as the API's enum.
v1::MotionCleanup CleanupToProto(const std::string& name) {
  switch (motion::MotionCleanupFromName(name).value()) {
    case motion::MotionCleanup::kRigid:
      return v1::MOTION_CLEANUP_RIGID;
    case motion::MotionCleanup::kFootLock:
      return v1::MOTION_CLEANUP_FOOT_LOCK;
    case motion::MotionCleanup::kNone:
      break;
  }
  return v1::MOTION_CLEANUP_NONE;
}

constexpr char kExitCodesHelp[] =
    "Exit codes: 0 ok, 1 failure (or not SERVING), 2 bad arguments or input file, 3 rejected by\n"
    "the server (INVALID_ARGUMENT), 4 unavailable (unreachable, loading, draining), 5 overloaded\n"
    "(RESOURCE_EXHAUSTED), 6 deadline exceeded, 7 cancelled.";

struct ClientArgs {
  std::string server = "localhost:50051";
  std::string audio, features;
  std::string live;                     // a file decoded here and sent as live PCM
  std::string pcm;                      // raw PCM from this path ("-" = stdin)
  int pcm_rate = -1, pcm_channels = 2;  // -1: not given
  std::string pcm_format = "s16le";
  double pace = -1;               // multiples of real time; -1 = not given (the input's default)
  std::vector<std::string> outs;  // .npy joints, .bvh / .glb animation
  std::string codes_out;
  std::string cleanup = "none";   // --cleanup: none, rigid, foot-lock
  std::string foot_contacts_out;  // (T, 4) uint8 .npy
  std::vector<int64_t> start_codes;
  int shift = 0;
  double temperature = 0, top_p = 1.0;
  int top_k = 0;
  std::optional<uint64_t> seed;  // unset: the server draws one (reported with the dance)
  bool low_latency = false, whole_file = false, quiet = false;
  bool health = false, info = false, models = false;
  std::string model;  // GenerateOptions.model
  std::string health_service;
  double deadline_seconds = 0;
  ChannelSecurity security;
  std::string token_file;  // a file holding the bearer token (not the token: argv is visible)
};

// Declares every flag on `app`, bound to `args`.
void AddFlags(CLI::App& app, ClientArgs& args) {
  app.add_option("--server", args.server, "host:port of bailando-server ($BAILANDO_SERVER)")
      ->envname("BAILANDO_SERVER")
      ->capture_default_str();
  CLI::Option* audio =
      app.add_option("--audio", args.audio, "an audio file (WAV, FLAC, OGG, Opus, MP3), streamed");
  CLI::Option* features =
      app.add_option("--features", args.features,
                     "music features (N, 438) float32/float64 .npy at 7.5 fps, streamed by frames");
  CLI::Option* live = app.add_option(
      "--live", args.live,
      "an audio file decoded here and streamed as live PCM (mono float32 at its rate) at "
      "real-time pace (--pace to change); prints the dance's latency at the end");
  CLI::Option* pcm = app.add_option(
      "--pcm", args.pcm,
      "raw interleaved PCM from this path, '-' = stdin (arecord -f S16_LE -r 48000 -c 2 | "
      "bailando-client --pcm - --pcm-rate 48000 ...), sent as it arrives until it ends (Ctrl-C "
      "ends the input and keeps the dance); needs --pcm-rate");
  app.add_option("--pcm-rate", args.pcm_rate, "with --pcm: sample rate in Hz (8000 - 192000)")
      ->needs(pcm);
  app.add_option("--pcm-channels", args.pcm_channels,
                 "with --pcm: interleaved channels (1 - 8), averaged to mono by the server")
      ->needs(pcm)
      ->capture_default_str();
  app.add_option("--pcm-format", args.pcm_format,
                 "with --pcm: sample encoding, s16le (signed 16-bit) or f32le (float32)")
      ->needs(pcm)
      ->check(CLI::IsMember({"s16le", "f32le"}))
      ->capture_default_str();
  audio->excludes(features)->excludes(live)->excludes(pcm);
  features->excludes(live)->excludes(pcm);
  live->excludes(pcm);
  app.add_option("--out", args.outs,
                 "output file, by extension (repeat for several): .npy joints (8N, 24, 3) float32 "
                 "world positions in metres, written as they arrive; .bvh or .glb animation on "
                 "the model's skeleton (docs/motion.md)");
  app.add_option("--codes-out", args.codes_out, "codes (N, 2) int64 .npy, columns (up, down)");
  app.add_option("--cleanup", args.cleanup,
                 "what the server does to the joints before sending them (docs/motion.md, "
                 "\"Cleanup\"): none (as generated), rigid (fixed bone lengths: joints = forward "
                 "kinematics of the rotations), foot-lock (rigid, feet pinned while in contact, no "
                 "joint under the floor)")
      ->check(CLI::IsMember(motion::MotionCleanupNames()))
      ->capture_default_str();
  app.add_option("--foot-contacts-out", args.foot_contacts_out,
                 "foot contacts (T, 4) uint8 .npy: left ankle, right ankle, left toe, right toe, "
                 "1 = in contact (docs/motion.md, \"Foot contacts\")");
  app.add_option("--start-codes", args.start_codes, "start codes U,D (default: the model's)")
      ->delimiter(',')
      ->expected(2)
      ->check(CLI::NonNegativeNumber);
  app.add_option("--shift", args.shift, "cyclic window shift (0 = default sliding window)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--temperature", args.temperature,
                 "0 = greedy (the reference's decoding); > 0 samples codes (at most 10)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--top-k", args.top_k, "with --temperature: only the k most probable codes")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--top-p", args.top_p, "with --temperature: nucleus mass in (0, 1]");
  app.add_option("--seed", args.seed,
                 "with --temperature: the random seed (same seed, same dance)");
  app.add_flag("--low-latency", args.low_latency,
               "emit frames as soon as their code exists (may differ from the offline decode "
               "near chunk edges); default: exact");
  app.add_option("--deadline", args.deadline_seconds, "give up after S seconds (exit 6)")
      ->check(CLI::PositiveNumber);
  app.add_option("--pace", args.pace,
                 "send the input at X times real time (--pace alone: 1 = as a live source would; "
                 "0 = as fast as possible). --features: default as fast as possible, --pace "
                 "sends 7.5 X frames per second; --live: default 1; --pcm: default 0 (as it "
                 "arrives)")
      ->expected(0, 1)
      ->default_str("1")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--whole-file", args.whole_file,
               "send the audio in one GenerateFromAudio request instead of a stream")
      ->needs(audio);
  app.add_flag("--quiet", args.quiet, "no progress bar, no summary");
  CLI::Option* health = app.add_flag("--health", args.health,
                                     "exit 0 iff the server (or --health-service) is SERVING");
  app.add_option("--health-service", args.health_service, "service name for --health")
      ->needs(health);
  CLI::Option* info =
      app.add_flag("--info", args.info, "print the served model's information")->excludes(health);
  app.add_option("--model", args.model,
                 "the model to generate with (and --info): NAME or NAME:VERSION (default: the "
                 "server's default model)");
  app.add_flag("--models", args.models,
               "list the server's models, their versions and states (ListModels)")
      ->excludes(health)
      ->excludes(info);
  CLI::Option* tls = app.add_flag("--tls", args.security.tls, "connect with TLS");
  app.add_option("--ca", args.security.ca_file,
                 "with --tls: PEM CA to check the server against (default: the system's roots)")
      ->needs(tls);
  CLI::Option* cert =
      app.add_option("--cert", args.security.cert_file, "with --tls: PEM client certificate (mTLS)")
          ->needs(tls);
  CLI::Option* key =
      app.add_option("--key", args.security.key_file, "with --tls: PEM key of --cert")->needs(tls);
  cert->needs(key);
  key->needs(cert);
  app.add_option("--token-file", args.token_file,
                 "a file whose first line is the bearer token ($BAILANDO_TOKEN_FILE)")
      ->envname("BAILANDO_TOKEN_FILE");
}

absl::StatusOr<std::vector<float>> ReadFeatures(const std::string& path) {
  ASSIGN_OR_RETURN(FloatRows rows, ReadFloatRows(path, {kMusicFeatureDim}, /*min_rows=*/2));
  return std::move(rows.values);
}

// A one-line progress bar on a terminal, redrawn at most 10 times a second.
class ProgressBar {
 public:
  ProgressBar(std::ostream& err, bool enabled) : err_(err), enabled_(enabled) {}
  void Update(int64_t frames, int64_t expected, bool force = false) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double seconds = frames / kDanceFps;
    if (expected > 0) {
      const int width = 30;
      const int filled =
          static_cast<int>(width * std::min<double>(1.0, static_cast<double>(frames) / expected));
      err_ << "\r[" << std::string(filled, '#') << std::string(width - filled, '-') << "] "
           << absl::StrFormat("%3.0f%% %lld/%lld frames (%.1f s of dance)",
                              100.0 * frames / expected, static_cast<long long>(frames),
                              static_cast<long long>(expected), seconds)
           << std::flush;
    } else {
      err_ << absl::StrFormat("\r%lld frames (%.1f s of dance)", static_cast<long long>(frames),
                              seconds)
           << std::flush;
    }
    drawn_ = true;
  }
  void Done() {
    if (enabled_ && drawn_) err_ << "\n";
  }

 private:
  std::ostream& err_;
  const bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_{};
};

int Fail(std::ostream& err, int code, const std::string& message) {
  err << "bailando-client: " << message << "\n";
  return code;
}

// A local problem (arguments, files): the project's exit code for its status.
int FailLocal(std::ostream& err, const absl::Status& status) {
  return Fail(err, ExitCodeFor(status), std::string(status.message()));
}

// The server's (or the channel's) final status.
int FailRemote(std::ostream& err, const absl::Status& status) {
  // The server's google.rpc.BadRequest: which fields to fix, one line each.
  for (const rpc::FieldViolation& violation : rpc::FieldViolations(status)) {
    err << "bailando-client: bad field: " << violation.field << "\n";
  }
  return Fail(err, RemoteExitCode(status),
              absl::StrCat(absl::StatusCodeToString(status.code()), ": ", status.message()));
}

void PrintSummary(std::ostream& out, const v1::GenerationSummary& s, const std::string& out_path) {
  const v1::Timings& t = s.timings();
  out << absl::StrFormat(
      "wrote %s: %lld frames (%.2f s at 60 fps) from %lld codes, %lld music frames\n", out_path,
      static_cast<long long>(s.frames()), s.frames() / kDanceFps, static_cast<long long>(s.codes()),
      static_cast<long long>(s.music_frames()));
  out << "beats: " << s.beat_times_seconds_size();
  for (int i = 0; i < std::min(8, s.beat_times_seconds_size()); ++i) {
    out << (i == 0 ? " at " : ", ") << absl::StrFormat("%.2f", s.beat_times_seconds(i));
  }
  if (s.beat_times_seconds_size() > 8) out << ", ...";
  out << (s.beat_times_seconds_size() > 0 ? " s" : "");
  if (s.bpm() > 0) out << absl::StrFormat(" (%.1f bpm)", s.bpm());
  out << "\n";
  out << absl::StrFormat(
      "timings: queue %.3f s, featurize %.3f s, first frame %.3f s, generation %.3f s, total %.3f "
      "s; "
      "%lld steps, mean batch %.2f\n",
      t.queue_wait_seconds(), t.featurize_seconds(), t.time_to_first_frame_seconds(),
      t.generation_seconds(), t.total_seconds(), static_cast<long long>(t.steps()),
      t.mean_batch_size());
}

// One line per version: "demo:2 READY fp32 5619470 bytes", a FAILED one with its reason.
int PrintModels(DanceClient& client, const CallOptions& call, std::ostream& out,
                std::ostream& err) {
  absl::StatusOr<v1::ListModelsResponse> models = client.ListModels(call);
  if (!models.ok()) return FailRemote(err, models.status());
  constexpr size_t kStatePrefix = sizeof("MODEL_VERSION_STATE_") - 1;
  for (const v1::ModelStatus& model : models->models()) {
    for (const v1::ModelVersionStatus& v : model.versions()) {
      out << absl::StrFormat("%s:%lld %s", model.name(), static_cast<long long>(v.version()),
                             v1::ModelVersionState_Name(v.state()).substr(kStatePrefix));
      if (!v.precision().empty()) out << " " << v.precision();
      out << absl::StrFormat(" %lld bytes", static_cast<long long>(v.memory_bytes()));
      if (!v.failure_reason().empty()) out << ": " << v.failure_reason();
      out << (model.name() == models->default_model() ? " (default model)\n" : "\n");
    }
  }
  return kExitOk;
}

int PrintInfo(DanceClient& client, const std::string& model, const CallOptions& call,
              std::ostream& out, std::ostream& err) {
  absl::StatusOr<v1::GetModelInfoResponse> info = client.GetModelInfo(model, call);
  if (!info.ok()) return FailRemote(err, info.status());
  out << absl::StrFormat(
      "model %s version %lld (%lld parameters%s), codebooks %lld/%lld, block size %lld, default "
      "start codes "
      "%lld,%lld, exact-mode lookahead %lld codes\nserver %s; precision %s%s; limits: %lld "
      "active + %lld queued streams (%lld per token; 0 = no limit), %.0f s audio, %lld music "
      "frames\n",
      info->name(), static_cast<long long>(info->model_version()),
      static_cast<long long>(info->num_parameters()), info->has_critic() ? ", actor-critic" : "",
      static_cast<long long>(info->codebook_size_up()),
      static_cast<long long>(info->codebook_size_down()),
      static_cast<long long>(info->block_size()),
      static_cast<long long>(info->default_start_code_up()),
      static_cast<long long>(info->default_start_code_down()),
      static_cast<long long>(info->decode_context_codes()), info->server_version(),
      info->precision().empty() ? "not reported (an older server)" : info->precision(),
      info->precision_fallback_reason().empty()
          ? ""
          : absl::StrCat(" (", info->precision_fallback_reason(), ")"),
      static_cast<long long>(info->limits().max_active_streams()),
      static_cast<long long>(info->limits().max_queued_streams()),
      static_cast<long long>(info->limits().max_streams_per_token()),
      info->limits().max_audio_seconds(),
      static_cast<long long>(info->limits().max_music_frames()));
  return kExitOk;
}

// The PcmFormat --pcm-* describe; INVALID_ARGUMENT naming the flag (the server would refuse the
// same values, naming its field).
absl::StatusOr<v1::PcmFormat> PcmFormatFromArgs(const ClientArgs& args) {
  if (args.pcm_rate == -1) {
    return absl::InvalidArgumentError("--pcm needs --pcm-rate (the sample rate in Hz)");
  }
  if (args.pcm_rate < kMinPcmSampleRateHz || args.pcm_rate > kMaxPcmSampleRateHz) {
    return absl::InvalidArgumentError(absl::StrCat("--pcm-rate ", args.pcm_rate, " is outside [",
                                                   kMinPcmSampleRateHz, ", ", kMaxPcmSampleRateHz,
                                                   "] Hz"));
  }
  if (args.pcm_channels < 1 || args.pcm_channels > kMaxPcmChannels) {
    return absl::InvalidArgumentError(absl::StrCat("--pcm-channels ", args.pcm_channels,
                                                   " is outside [1, ", kMaxPcmChannels, "]"));
  }
  v1::PcmFormat format;
  format.set_sample_rate_hz(args.pcm_rate);
  format.set_channels(args.pcm_channels);
  format.set_encoding(args.pcm_format == "f32le" ? v1::PCM_ENCODING_F32LE : v1::PCM_ENCODING_S16LE);
  return format;
}

// --live: the whole file decoded to mono at its own rate. Longer than the offline limit (a live
// stream may last hours on the server); the decoded samples are held in memory.
absl::StatusOr<MusicInput> DecodeLiveFile(const std::string& path) {
  AudioLimits limits;
  limits.max_duration_seconds = 2 * 3600.0;
  limits.max_input_bytes = int64_t{2} << 30;
  limits.max_decoded_samples = int64_t{2 * 3600} * 192000 * 2;
  ASSIGN_OR_RETURN(DecodedAudio decoded, DecodeAudioFile(path, limits));
  const int rate = static_cast<int>(std::lround(decoded.sample_rate));
  if (rate < kMinPcmSampleRateHz || rate > kMaxPcmSampleRateHz) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": sample rate ", decoded.sample_rate, " Hz is outside what a live stream takes [",
        kMinPcmSampleRateHz, ", ", kMaxPcmSampleRateHz, "] Hz"));
  }
  if (decoded.samples.empty()) return absl::InvalidArgumentError(absl::StrCat(path, " is empty"));
  return MusicInput::PcmSamples(std::move(decoded.samples), rate);
}

void PrintLatency(std::ostream& out, const GenerateStream& stream, const v1::StreamHeader& header) {
  const LatencyPercentiles p = SummarizeLatencies(stream.frame_latency_seconds());
  out << absl::StrFormat(
      "live latency (frame arrival - sending of its music sample, %lld frames): p50 %.3f s, p95 "
      "%.3f s, p99 %.3f s, max %.3f s; front-end delay %.3f s\n",
      static_cast<long long>(p.count), p.p50, p.p95, p.p99, p.max, header.feature_delay_seconds());
  const int64_t ahead =
      stream.pcm_send_log() != nullptr ? stream.pcm_send_log()->frames_ahead_of_music() : 0;
  if (ahead > 0) {
    out << absl::StrFormat(
        "warning: %lld frames arrived before their music was sent (counted as 0 s)\n",
        static_cast<long long>(ahead));
  }
}

int Generate(const ClientArgs& args, DanceClient& client, const CallOptions& call, const CliIo& io,
             std::ostream& out, std::ostream& err, bool err_is_tty) {
  const int inputs =
      !args.audio.empty() + !args.features.empty() + !args.live.empty() + !args.pcm.empty();
  if (inputs != 1) {
    return Fail(err, kExitBadArguments,
                "give exactly one of --audio, --features, --live and --pcm (see --help)");
  }
  if (args.pace >= 0 && !args.audio.empty()) {
    return Fail(err, kExitBadArguments,
                "--pace applies to --features, --live and --pcm (an --audio file is sent as fast "
                "as possible)");
  }
  std::optional<v1::PcmFormat> pcm_format;
  if (!args.pcm.empty()) {
    absl::StatusOr<v1::PcmFormat> format = PcmFormatFromArgs(args);
    if (!format.ok()) return FailLocal(err, format.status());
    pcm_format = *format;
  }
  if (args.outs.empty()) {
    return Fail(err, kExitBadArguments, "--out is required (joints.npy, dance.bvh or dance.glb)");
  }
  // Every output is checked before the stream starts; animation files need the rotations.
  std::vector<std::string> npy_outs;
  std::vector<std::pair<std::string, motion::DanceFileFormat>> dance_outs;
  for (const std::string& path : args.outs) {
    if (absl::EndsWith(absl::AsciiStrToLower(path), ".npy")) {
      npy_outs.push_back(path);
      continue;
    }
    absl::StatusOr<motion::DanceFileFormat> format = motion::DanceFileFormatFromPath(path);
    if (!format.ok())
      return FailLocal(
          err, absl::InvalidArgumentError(absl::StrCat(format.status().message(), " or .npy")));
    dance_outs.emplace_back(path, *format);
  }
  v1::GenerateOptions options;
  options.set_model(args.model);
  if (!dance_outs.empty()) options.mutable_output()->set_rotations(true);
  options.mutable_output()->set_cleanup(CleanupToProto(args.cleanup));
  if (!args.foot_contacts_out.empty()) options.mutable_output()->set_foot_contacts(true);
  if (args.start_codes.size() == 2) {
    options.set_start_code_up(args.start_codes[0]);
    options.set_start_code_down(args.start_codes[1]);
  }
  options.set_shift(args.shift);
  options.set_temperature(static_cast<float>(args.temperature));
  options.set_top_k(args.top_k);
  if (args.top_p != 1.0) options.set_top_p(static_cast<float>(args.top_p));
  if (args.seed) options.set_seed(*args.seed);
  if (args.low_latency) options.set_latency_mode(v1::LATENCY_MODE_LOW);

  std::unique_ptr<GenerateStream> stream;
  const bool live = !args.live.empty() || !args.pcm.empty();
  if (!args.audio.empty()) {
    absl::StatusOr<std::string> audio = ReadFile(args.audio);
    if (!audio.ok()) return FailLocal(err, audio.status());
    if (audio->empty()) return Fail(err, kExitBadArguments, absl::StrCat(args.audio, " is empty"));
    stream = args.whole_file
                 ? client.StartGenerateFromAudio(options, *std::move(audio), call)
                 : client.StartGenerate(options, MusicInput::Audio(*std::move(audio)), {}, call);
  } else if (live) {
    SendOptions send;
    send.stop_input = io.stop_input;
    MusicInput input;
    if (!args.live.empty()) {
      absl::StatusOr<MusicInput> decoded = DecodeLiveFile(args.live);
      if (!decoded.ok()) return FailLocal(err, decoded.status());
      input = *std::move(decoded);
      send.pcm_pace = args.pace >= 0 ? args.pace : 1.0;
    } else {
      std::shared_ptr<PcmByteSource> source;
      if (args.pcm == "-" && io.stdin_fd != STDIN_FILENO) {
        source = PcmSourceFromFd(io.stdin_fd);
      } else {
        absl::StatusOr<std::unique_ptr<PcmByteSource>> opened = OpenPcmSource(args.pcm);
        if (!opened.ok()) return FailLocal(err, opened.status());
        source = *std::move(opened);
      }
      input = MusicInput::PcmStream(std::move(source), *pcm_format);
      send.pcm_pace = args.pace >= 0 ? args.pace : 0.0;
    }
    stream = client.StartGenerate(options, std::move(input), send, call);
  } else {
    absl::StatusOr<std::vector<float>> features = ReadFeatures(args.features);
    if (!features.ok()) return FailLocal(err, features.status());
    SendOptions send;
    if (args.pace > 0) send.pace_fps = kMusicFps * args.pace;
    stream = client.StartGenerate(options, MusicInput::Features(*std::move(features)), send, call);
  }

  std::vector<NpyStreamWriter> joints(npy_outs.size());
  for (size_t i = 0; i < npy_outs.size(); ++i) {
    if (absl::Status opened = joints[i].Open(npy_outs[i], {kNumJoints, 3}); !opened.ok()) {
      stream->Cancel();
      stream->Finish().IgnoreError();  // the local error is what gets reported
      return FailLocal(err, opened);
    }
  }
  motion::RestSkeleton skeleton;
  motion::MotionFrames animation;
  ProgressBar progress(err, err_is_tty && !args.quiet);
  int64_t expected_frames = 0;
  std::vector<int64_t> codes;          // (N, 2) interleaved up, down
  std::vector<uint8_t> foot_contacts;  // (T, 4)
  absl::Status write_error;
  v1::GenerationSummary summary;
  GenerateCallbacks callbacks;
  v1::StreamHeader stream_header;
  callbacks.on_header = [&](const v1::StreamHeader& header) {
    stream_header = header;
    expected_frames = header.expected_frames();
    const auto& offsets = header.skeleton().rest_offsets();
    if (offsets.size() == kNumJoints * 3) {
      for (int j = 0; j < kNumJoints; ++j) {
        for (int c = 0; c < 3; ++c) skeleton.offsets[j][c] = offsets[3 * j + c];
      }
    } else if (!dance_outs.empty()) {
      write_error = absl::DataLossError("the server sent no skeleton for the rotations");
      stream->Cancel();
    }
  };
  callbacks.on_motion = [&](const v1::MotionChunk& motion) {
    for (NpyStreamWriter& writer : joints) {
      if (!write_error.ok()) break;
      write_error =
          writer.Append(absl::MakeConstSpan(motion.joints().data(), motion.joints().size()));
      if (!write_error.ok()) stream->Cancel();
    }
    if (!dance_outs.empty() && write_error.ok()) {
      if (motion.local_rotations_size() != motion.num_frames() * kNumJoints * 4 ||
          motion.root_positions_size() != motion.num_frames() * 3) {
        write_error = absl::DataLossError(
            absl::StrCat("the server sent ", motion.local_rotations_size(), " rotation values for ",
                         motion.num_frames(), " frames"));
        stream->Cancel();
      } else {
        animation.local_rotations.insert(animation.local_rotations.end(),
                                         motion.local_rotations().begin(),
                                         motion.local_rotations().end());
        animation.root_positions.insert(animation.root_positions.end(),
                                        motion.root_positions().begin(),
                                        motion.root_positions().end());
        animation.num_frames += motion.num_frames();
      }
    }
    if (!args.foot_contacts_out.empty() && write_error.ok()) {
      if (motion.foot_contacts_size() != motion.num_frames() * motion::kNumFootContacts) {
        write_error = absl::DataLossError(
            absl::StrCat("the server sent ", motion.foot_contacts_size(), " foot contacts for ",
                         motion.num_frames(), " frames"));
        stream->Cancel();
      } else {
        foot_contacts.insert(foot_contacts.end(), motion.foot_contacts().begin(),
                             motion.foot_contacts().end());
      }
    }
    for (int i = 0; i < motion.codes_up_size() && i < motion.codes_down_size(); ++i) {
      codes.push_back(motion.codes_up(i));
      codes.push_back(motion.codes_down(i));
    }
    progress.Update(motion.first_frame() + motion.num_frames(), expected_frames);
  };
  callbacks.on_summary = [&](const v1::GenerationSummary& s) {
    summary = s;
    progress.Update(s.frames(), expected_frames, /*force=*/true);
  };
  const absl::Status status = client.Consume(*stream, callbacks);
  progress.Done();
  if (!write_error.ok()) return Fail(err, kExitFailure, std::string(write_error.message()));
  if (absl::Status input_error = stream->send_error(); !input_error.ok()) {
    return FailLocal(err, input_error);
  }
  if (!status.ok()) return FailRemote(err, status);
  for (NpyStreamWriter& writer : joints) {
    if (absl::Status closed = writer.Close(); !closed.ok()) return FailLocal(err, closed);
  }
  for (const auto& [path, format] : dance_outs) {
    if (absl::Status written = motion::WriteDanceFile(path, skeleton, animation, kDanceFps);
        !written.ok()) {
      return FailLocal(err, written);
    }
  }
  if (!args.codes_out.empty()) {
    const int64_t n = static_cast<int64_t>(codes.size() / 2);
    if (absl::Status written =
            WriteNpy(args.codes_out, MakeNpy(absl::MakeConstSpan(codes), {n, 2}));
        !written.ok()) {
      return FailLocal(err, written);
    }
  }
  if (!args.foot_contacts_out.empty()) {
    NpyArray array;
    array.dtype = NpyDtype::kUInt8;
    array.shape = {static_cast<int64_t>(foot_contacts.size() / motion::kNumFootContacts),
                   motion::kNumFootContacts};
    array.data = std::move(foot_contacts);
    if (absl::Status written = WriteNpy(args.foot_contacts_out, array); !written.ok()) {
      return FailLocal(err, written);
    }
  }
  if (!args.quiet) {
    PrintSummary(out, summary, absl::StrJoin(args.outs, ", "));
    if (stream_header.temperature() > 0) {  // the seed that gives this dance again (--seed)
      out << "seed: " << stream_header.seed() << "\n";
    }
    if (live) PrintLatency(out, *stream, stream_header);
  }
  return kExitOk;
}

}  // namespace

std::string ClientUsage() {
  ClientArgs args;
  CLI::App app("bailando-client: streams music to bailando-server and writes the dance.",
               "bailando-client");
  AddFlags(app, args);
  app.footer(kExitCodesHelp);
  return app.help();
}

int RunClientCli(const std::vector<std::string>& arg_list, std::ostream& out, std::ostream& err,
                 bool err_is_tty) {
  return RunClientCli(arg_list, out, err, err_is_tty, CliIo{});
}

int RunClientCli(const std::vector<std::string>& arg_list, std::ostream& out, std::ostream& err,
                 bool err_is_tty, const CliIo& io) {
  ClientArgs args;
  CLI::App app("bailando-client: streams music to bailando-server and writes the dance.",
               "bailando-client");
  AddFlags(app, args);
  app.footer(kExitCodesHelp);
  try {
    app.parse(
        std::vector<std::string>(arg_list.rbegin(), arg_list.rend()));  // CLI11 pops from the back
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
      app.exit(e, out, err);
      return kExitOk;
    }
    return Fail(err, kExitBadArguments, absl::StrCat(e.what(), " (see --help)"));
  }
  CallOptions call;
  if (args.deadline_seconds > 0) call.deadline = absl::Seconds(args.deadline_seconds);
  if (!args.token_file.empty()) {
    absl::StatusOr<std::string> token = ReadFile(args.token_file, 64 << 10);
    if (!token.ok()) return Fail(err, kExitBadArguments, token.status().ToString());
    call.bearer_token = std::string(
        absl::StripAsciiWhitespace(absl::string_view(*token).substr(0, token->find('\n'))));
  }
  absl::StatusOr<std::unique_ptr<DanceClient>> connected =
      DanceClient::Connect(args.server, args.security);
  if (!connected.ok()) return Fail(err, kExitBadArguments, connected.status().ToString());
  std::unique_ptr<DanceClient> client = *std::move(connected);
  if (args.health) {
    if (args.deadline_seconds == 0) call.deadline = absl::Seconds(5);
    absl::StatusOr<bool> serving = client->CheckHealth(args.health_service, call);
    if (!serving.ok()) return FailRemote(err, serving.status());
    if (!args.quiet) out << (*serving ? "SERVING" : "NOT_SERVING") << "\n";
    return *serving ? kExitOk : kExitFailure;
  }
  if (args.info) return PrintInfo(*client, args.model, call, out, err);
  if (args.models) return PrintModels(*client, call, out, err);
  return Generate(args, *client, call, io, out, err, err_is_tty);
}

}  // namespace bailando::client
