// bailando-client: argument parsing, input loading, streaming to .npy, summary, exit codes.
#include "client/client_cli.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "client/dance_client.h"
#include "client/exit_codes.h"
#include "client/npy_stream_writer.h"
#include "core/common/npy.h"

namespace bailando::client {

int ExitCodeFor(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return kExitOk;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      return kExitRejected;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kFailedPrecondition:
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

std::string ClientUsage() {
  return "usage:\n"
         "  bailando-client --server HOST:PORT (--audio FILE | --features FILE.npy) --out "
         "joints.npy\n"
         "                  [--codes-out codes.npy] [--start-codes U,D] [--shift S] "
         "[--low-latency]\n"
         "                  [--deadline SECONDS] [--pace] [--whole-file] [--quiet]\n"
         "  bailando-client --server HOST:PORT --health [--health-service NAME]\n"
         "  bailando-client --server HOST:PORT --info\n"
         "\n"
         "  --server         host:port of bailando-server (default: $BAILANDO_SERVER or "
         "localhost:50051)\n"
         "  --audio FILE     an audio file (WAV, FLAC, OGG, Opus, MP3), streamed in chunks\n"
         "  --features FILE  music features (N, 438) float32/float64 .npy at 7.5 fps, streamed by "
         "frames\n"
         "  --out FILE       joints (8N, 24, 3) float32 .npy, world positions in metres, written "
         "as they arrive\n"
         "  --codes-out FILE codes (N, 2) int64 .npy, columns (up, down)\n"
         "  --start-codes U,D start codes (default: the model's)\n"
         "  --shift S        cyclic window shift (0 = default sliding window)\n"
         "  --low-latency    emit frames as soon as their code exists (may differ from the "
         "offline\n"
         "                   decode near chunk edges); default: exact\n"
         "  --deadline S     give up after S seconds (exit 6)\n"
         "  --pace           send feature frames at 7.5 fps, as a live source would\n"
         "  --whole-file     send the audio in one GenerateFromAudio request instead of a stream\n"
         "  --quiet          no progress bar, no summary\n"
         "  --health         exit 0 iff the server (or --health-service) reports SERVING\n"
         "  --info           print the served model's information\n"
         "\n"
         "exit codes: 0 ok, 1 failure (or not SERVING), 2 bad arguments/input file, 3 rejected by "
         "the\n"
         "server (INVALID_ARGUMENT), 4 unavailable/loading/draining, 5 overloaded "
         "(RESOURCE_EXHAUSTED),\n"
         "6 deadline exceeded, 7 cancelled\n";
}

namespace {

struct Args {
  std::map<std::string, std::string> values;
  std::map<std::string, bool> switches;
  bool Has(const std::string& name) const { return values.count(name) > 0; }
  bool Switch(const std::string& name) const { return switches.count(name) > 0; }
};

absl::StatusOr<Args> ParseArgs(const std::vector<std::string>& args) {
  static const char* kValued[] = {"server",      "audio", "features", "out",           "codes-out",
                                  "start-codes", "shift", "deadline", "health-service"};
  static const char* kSwitches[] = {"low-latency", "pace", "whole-file", "quiet",
                                    "health",      "info", "help"};
  Args parsed;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string arg = args[i];
    if (arg.rfind("--", 0) != 0)
      return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", arg, "'"));
    arg = arg.substr(2);
    std::optional<std::string> inline_value;
    if (const size_t eq = arg.find('='); eq != std::string::npos) {
      inline_value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    }
    bool known = false;
    for (const char* name : kValued) {
      if (arg != name) continue;
      known = true;
      if (inline_value) {
        parsed.values[arg] = *inline_value;
      } else if (i + 1 < args.size()) {
        parsed.values[arg] = args[++i];
      } else {
        return absl::InvalidArgumentError(absl::StrCat("--", arg, " needs a value"));
      }
    }
    for (const char* name : kSwitches) {
      if (arg != name) continue;
      known = true;
      if (inline_value)
        return absl::InvalidArgumentError(absl::StrCat("--", arg, " takes no value"));
      parsed.switches[arg] = true;
    }
    if (!known) return absl::InvalidArgumentError(absl::StrCat("unknown flag --", arg));
  }
  return parsed;
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrCat("cannot read ", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

absl::StatusOr<std::vector<float>> ReadFeatures(const std::string& path) {
  absl::StatusOr<NpyArray> array = ReadNpy(path);
  if (!array.ok())
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", array.status().message()));
  if (array->shape.size() != 2 || array->shape[1] != kFeatureDim || array->shape[0] < 2) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": shape ", array->ShapeString(),
                                                   ", expected (N >= 2, 438) music features"));
  }
  if (array->dtype != NpyDtype::kFloat32 && array->dtype != NpyDtype::kFloat64) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": dtype ", NpyDtypeName(array->dtype),
                                                   ", expected float32 or float64"));
  }
  return array->ToFloat();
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
    const double seconds = frames / 60.0;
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

int FailStatus(std::ostream& err, const absl::Status& status) {
  return Fail(err, ExitCodeFor(status),
              absl::StrCat(absl::StatusCodeToString(status.code()), ": ", status.message()));
}

void PrintSummary(std::ostream& out, const v1::GenerationSummary& s, const std::string& out_path) {
  const v1::Timings& t = s.timings();
  out << absl::StrFormat(
      "wrote %s: %lld frames (%.2f s at 60 fps) from %lld codes, %lld music frames\n", out_path,
      static_cast<long long>(s.frames()), s.frames() / 60.0, static_cast<long long>(s.codes()),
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

}  // namespace

int RunClientCli(const std::vector<std::string>& arg_list, std::ostream& out, std::ostream& err,
                 bool err_is_tty) {
  absl::StatusOr<Args> parsed = ParseArgs(arg_list);
  if (!parsed.ok())
    return Fail(err, kExitBadArguments,
                absl::StrCat(parsed.status().message(), "\n", ClientUsage()));
  const Args& args = *parsed;
  if (args.Switch("help")) {
    out << ClientUsage();
    return kExitOk;
  }
  std::string server = "localhost:50051";
  if (const char* env = std::getenv("BAILANDO_SERVER"); env != nullptr && *env != '\0')
    server = env;
  if (args.Has("server")) server = args.values.at("server");
  CallOptions call;
  if (args.Has("deadline")) {
    double seconds = 0;
    if (!absl::SimpleAtod(args.values.at("deadline"), &seconds) || !(seconds > 0) ||
        !std::isfinite(seconds)) {
      return Fail(err, kExitBadArguments, "--deadline needs a positive number of seconds");
    }
    call.deadline = absl::Seconds(seconds);
  }
  std::unique_ptr<DanceClient> client = DanceClient::Connect(server);

  if (args.Switch("health")) {
    if (!args.Has("deadline")) call.deadline = absl::Seconds(5);
    const std::string service = args.Has("health-service") ? args.values.at("health-service") : "";
    absl::StatusOr<bool> serving = client->CheckHealth(service, call);
    if (!serving.ok()) return FailStatus(err, serving.status());
    if (!args.Switch("quiet")) out << (*serving ? "SERVING" : "NOT_SERVING") << "\n";
    return *serving ? kExitOk : kExitFailure;
  }
  if (args.Switch("info")) {
    absl::StatusOr<v1::GetModelInfoResponse> info = client->GetModelInfo(call);
    if (!info.ok()) return FailStatus(err, info.status());
    out << absl::StrFormat(
        "model %s (%lld parameters%s), codebooks %lld/%lld, block size %lld, default start codes "
        "%lld,%lld, "
        "exact-mode lookahead %lld codes\nserver %s; limits: %lld active + %lld queued streams, "
        "%.0f s audio, "
        "%lld music frames\n",
        info->name(), static_cast<long long>(info->num_parameters()),
        info->has_critic() ? ", actor-critic" : "",
        static_cast<long long>(info->codebook_size_up()),
        static_cast<long long>(info->codebook_size_down()),
        static_cast<long long>(info->block_size()),
        static_cast<long long>(info->default_start_code_up()),
        static_cast<long long>(info->default_start_code_down()),
        static_cast<long long>(info->decode_context_codes()), info->server_version(),
        static_cast<long long>(info->limits().max_active_streams()),
        static_cast<long long>(info->limits().max_queued_streams()),
        info->limits().max_audio_seconds(),
        static_cast<long long>(info->limits().max_music_frames()));
    return kExitOk;
  }

  if (args.Has("audio") == args.Has("features")) {
    return Fail(err, kExitBadArguments,
                absl::StrCat("give exactly one of --audio and --features\n", ClientUsage()));
  }
  if (!args.Has("out")) return Fail(err, kExitBadArguments, "--out joints.npy is required");
  v1::GenerateOptions options;
  if (args.Has("start-codes")) {
    std::vector<std::string> parts = absl::StrSplit(args.values.at("start-codes"), ',');
    int64_t up = 0, down = 0;
    if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &up) ||
        !absl::SimpleAtoi(parts[1], &down)) {
      return Fail(err, kExitBadArguments, "--start-codes needs two integers U,D (e.g. 423,12)");
    }
    options.set_start_code_up(up);
    options.set_start_code_down(down);
  }
  if (args.Has("shift")) {
    int shift = 0;
    if (!absl::SimpleAtoi(args.values.at("shift"), &shift))
      return Fail(err, kExitBadArguments, "--shift needs an integer");
    options.set_shift(shift);
  }
  if (args.Switch("low-latency")) options.set_latency_mode(v1::LATENCY_MODE_LOW);

  std::unique_ptr<GenerateStream> stream;
  int64_t expected_frames = 0;
  if (args.Has("audio")) {
    absl::StatusOr<std::string> audio = ReadFile(args.values.at("audio"));
    if (!audio.ok()) return Fail(err, kExitBadArguments, std::string(audio.status().message()));
    if (audio->empty())
      return Fail(err, kExitBadArguments, absl::StrCat(args.values.at("audio"), " is empty"));
    stream = args.Switch("whole-file")
                 ? client->StartGenerateFromAudio(options, *std::move(audio), call)
                 : client->StartGenerate(options, MusicInput::Audio(*std::move(audio)), {}, call);
  } else {
    if (args.Switch("whole-file"))
      return Fail(err, kExitBadArguments, "--whole-file is for --audio");
    absl::StatusOr<std::vector<float>> features = ReadFeatures(args.values.at("features"));
    if (!features.ok())
      return Fail(err, kExitBadArguments, std::string(features.status().message()));
    SendOptions send;
    if (args.Switch("pace")) send.pace_fps = 7.5;
    stream = client->StartGenerate(options, MusicInput::Features(*std::move(features)), send, call);
  }

  const std::string out_path = args.values.at("out");
  NpyStreamWriter joints;
  if (absl::Status opened = joints.Open(out_path, {kNumJoints, 3}); !opened.ok()) {
    stream->Cancel();
    stream->Finish().IgnoreError();  // the local error is what gets reported
    return Fail(err, kExitBadArguments, std::string(opened.message()));
  }
  const bool quiet = args.Switch("quiet");
  ProgressBar progress(err, err_is_tty && !quiet);
  std::vector<int64_t> codes;  // (N, 2) interleaved up, down
  absl::Status write_error;
  v1::GenerationSummary summary;
  GenerateCallbacks callbacks;
  callbacks.on_header = [&](const v1::StreamHeader& header) {
    expected_frames = header.expected_frames();
  };
  callbacks.on_motion = [&](const v1::MotionChunk& motion) {
    if (write_error.ok()) {
      write_error =
          joints.Append(absl::MakeConstSpan(motion.joints().data(), motion.joints().size()));
      if (!write_error.ok()) stream->Cancel();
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
  const absl::Status status = client->Consume(*stream, callbacks);
  progress.Done();
  if (!write_error.ok()) {
    joints.Abort();
    return Fail(err, kExitFailure, std::string(write_error.message()));
  }
  if (!status.ok()) {
    joints.Abort();
    return FailStatus(err, status);
  }
  if (absl::Status closed = joints.Close(); !closed.ok())
    return Fail(err, kExitFailure, std::string(closed.message()));
  if (args.Has("codes-out")) {
    const int64_t n = static_cast<int64_t>(codes.size() / 2);
    if (absl::Status written =
            WriteNpy(args.values.at("codes-out"), MakeNpy(absl::MakeConstSpan(codes), {n, 2}));
        !written.ok()) {
      return Fail(err, kExitFailure, std::string(written.message()));
    }
  }
  if (!quiet) PrintSummary(out, summary, out_path);
  return kExitOk;
}

}  // namespace bailando::client
