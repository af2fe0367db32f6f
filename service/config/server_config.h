// The server's effective configuration: every knob of the service in one struct, validated and
// printed at start-up. Flags and environment variables fill it (server_flags.h).
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "core/audio/music_features.h"
#include "service/scheduling/scheduler_config.h"

namespace bailando::service {

struct ServerConfig {
  // Where to listen for gRPC, "host:port" (port 0 = pick a free one).
  std::string listen_address = "0.0.0.0:50051";
  // Prometheus /metrics and /healthz over HTTP, "host:port"; empty = no metrics endpoint.
  // Loopback by default: the metrics and /healthz are not for the open network. The container
  // image sets 0.0.0.0:9090 (BAILANDO_METRICS_LISTEN) for the orchestrator's probes and scrapes.
  std::string metrics_address = "127.0.0.1:9090";
  // The HTTP/JSON gateway and the web page (service/http/http_gateway.h), "host:port"; empty = off.
  std::string http_address;
  // The page's files; empty = share/bailando/web beside the binary's directory (bin/../share/...),
  // where the build tree and `cmake --install` both put them.
  std::string web_root;
  // Access-Control-Allow-Origin of the HTTP API (a page served from another origin); empty = none.
  std::string http_cors_origin;
  // HTTP requests served at once (each streaming generation holds one until it ends).
  int http_threads = 16;
  // Model directory (config.json + weights) as written by tools/convert_bailando_checkpoint.py or
  // `bailando init-model`: a repository of one model (named by its config's "name", version 1),
  // loaded once. Exactly one of model_dir and model_repository is set.
  std::string model_dir;
  // A model repository, laid out <dir>/<name>/<version>/ (version: a positive integer; each a
  // model directory as above), re-read every model_poll_interval and on SIGHUP
  // (service/models/model_repository.h).
  std::string model_repository;
  // The model GenerateOptions.model = "" takes; empty = the repository's only model (several
  // models and none named: INVALID_ARGUMENT at start-up). model_repository only.
  std::string default_model;
  // How often the repository is re-read (0 = only at start-up and on SIGHUP).
  absl::Duration model_poll_interval = absl::Seconds(10);
  // A version whose folder holds more bytes fails to load (FAILED) instead of filling memory.
  // 4 GiB: room for several times the full-size model (610 MB of float32 safetensors, README).
  int64_t max_model_bytes = int64_t{4} << 30;
  // TLS (PEM files): a certificate chain and its key serve TLS instead of plaintext; with a client
  // CA, clients must present a certificate it signed (mTLS). All empty = plaintext (behind a mesh
  // or on a private network).
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_client_ca_file;
  // Bearer tokens, one per line (service/rpc/auth.h); empty = no authentication. Re-read on SIGHUP.
  std::string auth_tokens_file;
  // gRPC server reflection (what grpcurl uses to discover the API without the .proto). Off on a
  // server whose API should not be listed to anyone who connects.
  bool reflection = true;

  // --- batching worker pool ---
  // Batch size, queue delay, workers, first-frame priority, nice
  // (service/scheduling/scheduler_config.h).
  SchedulerConfig scheduler;
  int intra_op_threads = 0;  // LibTorch threads per forward pass (0 = LibTorch's default)
  // The GPT's linear-layer arithmetic, fp32 | bf16 | int8 (core/model/precision.h); empty = the
  // model config's "precision", else fp32. bf16 on a CPU without AVX512-BF16 runs fp32 (logged).
  std::string precision;
  int featurize_threads = 1;  // audio decode + features (never on gRPC threads)
  // Streaming decode: after a stream's first motion chunk (sent as soon as possible), the decoder
  // runs when this many new codes are ready (1 code = 8 frames). See docs/service.md.
  int min_codes_per_chunk = 16;

  // --- admission and backpressure ---
  int max_active_streams = 32;  // streams being generated (or receiving input) at once
  int max_queued_streams = 64;  // streams waiting for an active slot; beyond: RESOURCE_EXHAUSTED
  int outbox_messages = 8;      // per-stream messages waiting for a slow reader before it pauses
  absl::Duration drain_timeout = absl::Seconds(30);  // SIGTERM: how long in-flight streams may take
  // Streams (active + queued) one bearer token may hold; beyond: RESOURCE_EXHAUSTED. Without
  // auth_tokens_file every stream is the one anonymous client's. 0 = no limit. 32, the default
  // max_active_streams: one token alone can still use every slot, but never the queue as well,
  // so another token's stream always finds a place and takes a freed slot in turn (Admission).
  int max_streams_per_token = 32;

  // --- time limits (what one client can hold; docs/service.md "Time limits") ---
  absl::Duration options_timeout = absl::Seconds(10);  // call start -> its options message
  absl::Duration idle_timeout = absl::Seconds(30);     // between input messages while input is open
  absl::Duration max_stream_duration = absl::Minutes(30);  // call start -> its end
  // A live (PCM) stream's whole-call limit instead of max_stream_duration; also its music:
  // at most this x 7.5 music frames, however fast the samples come.
  absl::Duration max_live_duration = absl::Hours(4);
  absl::Duration write_stall_timeout = absl::Seconds(30);  // one response the client does not read
  int max_pending_calls = 64;  // Generate calls that have not sent their options yet

  // --- input validation ---
  int64_t max_message_bytes = 4 << 20;  // one Generate request message
  int64_t max_audio_bytes = 64 << 20;   // one audio input (also GenerateFromAudio's message)
  double max_audio_seconds = 600;       // longer audio is rejected, not truncated
  // Decoding cost of one audio input: samples before the downmix (rate x channels x seconds);
  // refused from the header, before decoding (600 s of 48 kHz stereo, about 1 s of CPU).
  int64_t max_decoded_samples = AudioLimits::kDefaultMaxDecodedSamples;
  int64_t max_music_frames = 4500;  // feature frames per stream (10 minutes at 7.5 fps)
  // Input bytes buffered across all calls (audio, feature frames, whole-file and extraction
  // requests); beyond, RESOURCE_EXHAUSTED at once. 768 MiB: with the full-size model's measured
  // peak (1085 MiB, 8 streams) and a long song's featurisation (110 MiB) it fits deploy/k8s's
  // 2 GiB limit (server_config_test checks the manifest).
  int64_t max_buffered_bytes = int64_t{768} << 20;

  // OK, or INVALID_ARGUMENT naming the first bad field and its allowed range.
  absl::Status Validate() const;
  // One "name=value" per line, in declaration order.
  std::string ToString() const;
};

}  // namespace bailando::service
