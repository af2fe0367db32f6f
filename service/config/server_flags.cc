// Flag definitions of bailando-server and their environment-variable twins.
#include "service/config/server_flags.h"

#include <cstdlib>

#include "absl/flags/flag.h"
#include "absl/flags/reflection.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "service/config/scheduler_flags.h"

namespace {
const bailando::service::ServerConfig kDefaults;
}  // namespace

ABSL_FLAG(std::string, listen, kDefaults.listen_address,
          "gRPC listen address host:port (port 0 = any)");
ABSL_FLAG(std::string, metrics_listen, kDefaults.metrics_address,
          "Prometheus /metrics + /healthz HTTP address host:port; empty = off");
ABSL_FLAG(std::string, http_listen, kDefaults.http_address,
          "HTTP/JSON API + web page address host:port (port 0 = any); empty = off");
ABSL_FLAG(std::string, web_root, kDefaults.web_root,
          "The web page's files; empty = share/bailando/web beside the binary");
ABSL_FLAG(std::string, http_cors_origin, kDefaults.http_cors_origin,
          "Access-Control-Allow-Origin of the HTTP API; empty = no CORS");
ABSL_FLAG(int, http_threads, kDefaults.http_threads,
          "HTTP connections served at once (an open connection, a streaming generation or a live "
          "socket, holds one)");
ABSL_FLAG(std::string, model_dir, kDefaults.model_dir,
          "Model directory (config.json + weights): one model, version 1 (or --model_repository)");
ABSL_FLAG(std::string, model_repository, kDefaults.model_repository,
          "Model repository DIR/<name>/<version>/ (versions: positive integers), re-read every "
          "--model_poll_interval and on SIGHUP (or --model_dir)");
ABSL_FLAG(std::string, default_model, kDefaults.default_model,
          "The model of GenerateOptions.model = \"\"; empty = the repository's only model");
ABSL_FLAG(absl::Duration, model_poll_interval, kDefaults.model_poll_interval,
          "How often --model_repository is re-read (e.g. 10s; 0 = only at start and on SIGHUP)");
ABSL_FLAG(int64_t, max_model_bytes, kDefaults.max_model_bytes,
          "A model version whose folder holds more bytes fails to load (FAILED)");
ABSL_FLAG(std::string, tls_cert_file, kDefaults.tls_cert_file,
          "PEM certificate chain: serve TLS (with --tls_key_file)");
ABSL_FLAG(std::string, tls_key_file, kDefaults.tls_key_file, "PEM private key of --tls_cert_file");
ABSL_FLAG(std::string, tls_client_ca_file, kDefaults.tls_client_ca_file,
          "PEM CA: require client certificates it signed (mTLS)");
ABSL_FLAG(std::string, auth_tokens_file, kDefaults.auth_tokens_file,
          "Bearer tokens, one per line (re-read on SIGHUP); empty = no authentication");
ABSL_FLAG(bool, reflection, kDefaults.reflection,
          "Serve gRPC reflection (grpcurl can list and call the API)");
// The scheduler's flags (--max_batch ... --worker_nice) are defined in scheduler_flags.cc.
ABSL_FLAG(int, intra_op_threads, kDefaults.intra_op_threads,
          "LibTorch threads per forward pass (0 = LibTorch default)");
ABSL_FLAG(std::string, precision, kDefaults.precision,
          "GPT linear-layer arithmetic: fp32 | bf16 | int8; empty = the model config's "
          "\"precision\", else fp32 (bf16 without CPU support runs fp32)");
ABSL_FLAG(int, featurize_threads, kDefaults.featurize_threads, "Audio decode + feature threads");
ABSL_FLAG(int, min_codes_per_chunk, kDefaults.min_codes_per_chunk,
          "Streaming decode: new codes per motion chunk after the first (1 code = 8 frames)");
ABSL_FLAG(int, max_active_streams, kDefaults.max_active_streams, "Streams generating at once");
ABSL_FLAG(int, max_queued_streams, kDefaults.max_queued_streams,
          "Streams waiting for an active slot; beyond: RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_streams_per_token, kDefaults.max_streams_per_token,
          "Streams (active + queued) one bearer token may hold; beyond: RESOURCE_EXHAUSTED. "
          "Not applied without --auth_tokens_file (callers cannot be told apart). 0 = no limit");
ABSL_FLAG(int, outbox_messages, kDefaults.outbox_messages,
          "Messages buffered per stream for a slow reader before its generation pauses");
ABSL_FLAG(absl::Duration, options_timeout, kDefaults.options_timeout,
          "A Generate call without its options message after this ends (DEADLINE_EXCEEDED)");
ABSL_FLAG(absl::Duration, idle_timeout, kDefaults.idle_timeout,
          "A stream whose input is open but silent this long ends (DEADLINE_EXCEEDED)");
ABSL_FLAG(absl::Duration, max_stream_duration, kDefaults.max_stream_duration,
          "A stream running longer ends (DEADLINE_EXCEEDED)");
ABSL_FLAG(absl::Duration, max_live_duration, kDefaults.max_live_duration,
          "A live (PCM) stream running longer ends (DEADLINE_EXCEEDED), instead of "
          "max_stream_duration; also its music: at most this much");
ABSL_FLAG(absl::Duration, write_stall_timeout, kDefaults.write_stall_timeout,
          "A stream whose client reads no response this long is cancelled");
ABSL_FLAG(int, max_pending_calls, kDefaults.max_pending_calls,
          "Generate calls waiting for their options; beyond: RESOURCE_EXHAUSTED");
ABSL_FLAG(absl::Duration, drain_timeout, kDefaults.drain_timeout,
          "On SIGTERM/SIGINT: time in-flight streams get to finish");
ABSL_FLAG(int64_t, max_message_bytes, kDefaults.max_message_bytes,
          "Largest Generate request message");
ABSL_FLAG(int64_t, max_audio_bytes, kDefaults.max_audio_bytes, "Largest audio input (bytes)");
ABSL_FLAG(double, max_audio_seconds, kDefaults.max_audio_seconds, "Longest audio input (seconds)");
ABSL_FLAG(int64_t, max_decoded_samples, kDefaults.max_decoded_samples,
          "Most decoded samples (rate x channels x seconds) of one audio input");
ABSL_FLAG(int64_t, max_buffered_bytes, kDefaults.max_buffered_bytes,
          "Input bytes buffered across all calls; beyond: RESOURCE_EXHAUSTED");
ABSL_FLAG(int64_t, max_music_frames, kDefaults.max_music_frames,
          "Most feature frames per stream (7.5 fps)");

namespace bailando::service {

const std::vector<std::string>& ServerFlagNames() {
  static const std::vector<std::string> names = {"listen",
                                                 "metrics_listen",
                                                 "http_listen",
                                                 "web_root",
                                                 "http_cors_origin",
                                                 "http_threads",
                                                 "model_dir",
                                                 "model_repository",
                                                 "default_model",
                                                 "model_poll_interval",
                                                 "max_model_bytes",
                                                 "tls_cert_file",
                                                 "tls_key_file",
                                                 "tls_client_ca_file",
                                                 "auth_tokens_file",
                                                 "reflection",
                                                 "max_batch",
                                                 "max_queue_delay",
                                                 "model_threads",
                                                 "first_frame_batch",
                                                 "first_frame_workers",
                                                 "worker_nice",
                                                 "intra_op_threads",
                                                 "precision",
                                                 "featurize_threads",
                                                 "min_codes_per_chunk",
                                                 "max_active_streams",
                                                 "max_queued_streams",
                                                 "max_streams_per_token",
                                                 "outbox_messages",
                                                 "drain_timeout",
                                                 "options_timeout",
                                                 "idle_timeout",
                                                 "max_stream_duration",
                                                 "max_live_duration",
                                                 "write_stall_timeout",
                                                 "max_pending_calls",
                                                 "max_message_bytes",
                                                 "max_audio_bytes",
                                                 "max_audio_seconds",
                                                 "max_decoded_samples",
                                                 "max_music_frames",
                                                 "max_buffered_bytes"};
  return names;
}

std::string EnvironmentVariableFor(const std::string& flag_name) {
  return absl::StrCat("BAILANDO_", absl::AsciiStrToUpper(flag_name));
}

absl::Status ApplyEnvironmentToFlags() {
  for (const std::string& name : ServerFlagNames()) {
    const std::string variable = EnvironmentVariableFor(name);
    const char* value = std::getenv(variable.c_str());
    if (value == nullptr) continue;
    absl::CommandLineFlag* flag = absl::FindCommandLineFlag(name);
    if (flag == nullptr)
      return absl::InternalError(absl::StrCat("flag --", name, " is not defined"));
    std::string error;
    if (!flag->ParseFrom(value, &error)) {
      return absl::InvalidArgumentError(absl::StrCat(variable, "='", value, "': ", error));
    }
  }
  return absl::OkStatus();
}

ServerConfig ServerConfigFromFlags() {
  ServerConfig config;
  config.listen_address = absl::GetFlag(FLAGS_listen);
  config.metrics_address = absl::GetFlag(FLAGS_metrics_listen);
  config.http_address = absl::GetFlag(FLAGS_http_listen);
  config.web_root = absl::GetFlag(FLAGS_web_root);
  config.http_cors_origin = absl::GetFlag(FLAGS_http_cors_origin);
  config.http_threads = absl::GetFlag(FLAGS_http_threads);
  config.model_dir = absl::GetFlag(FLAGS_model_dir);
  config.model_repository = absl::GetFlag(FLAGS_model_repository);
  config.default_model = absl::GetFlag(FLAGS_default_model);
  config.model_poll_interval = absl::GetFlag(FLAGS_model_poll_interval);
  config.max_model_bytes = absl::GetFlag(FLAGS_max_model_bytes);
  config.scheduler = SchedulerConfigFromFlags();
  config.intra_op_threads = absl::GetFlag(FLAGS_intra_op_threads);
  config.precision = absl::GetFlag(FLAGS_precision);
  config.featurize_threads = absl::GetFlag(FLAGS_featurize_threads);
  config.min_codes_per_chunk = absl::GetFlag(FLAGS_min_codes_per_chunk);
  config.max_active_streams = absl::GetFlag(FLAGS_max_active_streams);
  config.max_queued_streams = absl::GetFlag(FLAGS_max_queued_streams);
  config.max_streams_per_token = absl::GetFlag(FLAGS_max_streams_per_token);
  config.outbox_messages = absl::GetFlag(FLAGS_outbox_messages);
  config.drain_timeout = absl::GetFlag(FLAGS_drain_timeout);
  config.options_timeout = absl::GetFlag(FLAGS_options_timeout);
  config.idle_timeout = absl::GetFlag(FLAGS_idle_timeout);
  config.max_stream_duration = absl::GetFlag(FLAGS_max_stream_duration);
  config.max_live_duration = absl::GetFlag(FLAGS_max_live_duration);
  config.write_stall_timeout = absl::GetFlag(FLAGS_write_stall_timeout);
  config.max_pending_calls = absl::GetFlag(FLAGS_max_pending_calls);
  config.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  config.max_audio_bytes = absl::GetFlag(FLAGS_max_audio_bytes);
  config.max_audio_seconds = absl::GetFlag(FLAGS_max_audio_seconds);
  config.reflection = absl::GetFlag(FLAGS_reflection);
  config.tls_cert_file = absl::GetFlag(FLAGS_tls_cert_file);
  config.tls_key_file = absl::GetFlag(FLAGS_tls_key_file);
  config.tls_client_ca_file = absl::GetFlag(FLAGS_tls_client_ca_file);
  config.auth_tokens_file = absl::GetFlag(FLAGS_auth_tokens_file);
  config.max_decoded_samples = absl::GetFlag(FLAGS_max_decoded_samples);
  config.max_music_frames = absl::GetFlag(FLAGS_max_music_frames);
  config.max_buffered_bytes = absl::GetFlag(FLAGS_max_buffered_bytes);
  return config;
}

}  // namespace bailando::service
