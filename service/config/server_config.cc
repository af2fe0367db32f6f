// ServerConfig validation and printing.
#include "service/config/server_config.h"

#include "absl/strings/str_cat.h"
#include "core/model/precision.h"
#include "service/config/range_check.h"

namespace bailando::service {
absl::Status ServerConfig::Validate() const {
  if (listen_address.empty())
    return absl::InvalidArgumentError("server config: listen_address is empty");
  if (model_dir.empty() == model_repository.empty()) {
    return absl::InvalidArgumentError(
        "server config: set one of model_dir (--model_dir, one model) and model_repository "
        "(--model_repository, models and versions)");
  }
  if (!default_model.empty() && model_repository.empty()) {
    return absl::InvalidArgumentError(
        "server config: default_model names a model of model_repository (--model_dir serves one)");
  }
  if (absl::Status status = CheckRanges(
          {{"model_poll_interval", model_poll_interval, absl::ZeroDuration(), absl::Hours(24)}});
      !status.ok()) {
    return status;
  }
  if (absl::Status status = scheduler.Validate(); !status.ok()) return status;
  if (absl::Status status = CheckRanges({
          {"intra_op_threads", intra_op_threads, 0, 1024},
          {"featurize_threads", featurize_threads, 1, 256},
          {"min_codes_per_chunk", min_codes_per_chunk, 1, 4096},
          {"max_active_streams", max_active_streams, 1, 1 << 20},
          {"max_queued_streams", max_queued_streams, 0, 1 << 20},
          {"max_streams_per_token", max_streams_per_token, 0, 1 << 20},
          {"max_pending_calls", max_pending_calls, 1, 1 << 20},
          {"http_threads", http_threads, 1, 4096},
          {"outbox_messages", outbox_messages, 1, 1 << 16},
          {"max_message_bytes", max_message_bytes, 1024, int64_t{1} << 30},
          {"max_audio_bytes", max_audio_bytes, 1024, int64_t{1} << 31},
          {"max_music_frames", max_music_frames, 2, int64_t{1} << 24},
          {"max_decoded_samples", max_decoded_samples, 1000, int64_t{1} << 40},
          {"max_buffered_bytes", max_buffered_bytes, int64_t{1} << 20, int64_t{1} << 40},
          {"max_model_bytes", max_model_bytes, 1, int64_t{1} << 40},
      });
      !status.ok()) {
    return status;
  }
  if (!(max_audio_seconds > 0 && max_audio_seconds <= 24 * 3600)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "server config: max_audio_seconds = ", max_audio_seconds, " is outside (0, 86400]"));
  }
  // The largest response: ExtractFeatures of the longest audio at 60 fps, (T, 438) float32 plus
  // beats, must stay under protobuf's 2 GiB message limit (with room for the rest).
  constexpr double kFeatureBytesPerSecond60 = 60.0 * 438 * 4;
  constexpr double kMaxResponseBytes = 1.5 * (int64_t{1} << 30);
  if (max_audio_seconds * kFeatureBytesPerSecond60 > kMaxResponseBytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "server config: max_audio_seconds = ", max_audio_seconds,
        " would let a 60 fps ExtractFeatures response pass protobuf's 2 GiB limit (at most ",
        static_cast<int64_t>(kMaxResponseBytes / kFeatureBytesPerSecond60), " s)"));
  }
  if (!precision.empty()) {
    if (absl::StatusOr<model::Precision> parsed = model::ParsePrecision(precision); !parsed.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("server config: precision: ", parsed.status().message()));
    }
  }
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return absl::InvalidArgumentError(
        "server config: tls_cert_file and tls_key_file come together (one is missing)");
  }
  if (!tls_client_ca_file.empty() && tls_cert_file.empty()) {
    return absl::InvalidArgumentError(
        "server config: tls_client_ca_file (mTLS) needs tls_cert_file and tls_key_file");
  }
  if (drain_timeout < absl::ZeroDuration()) {
    return absl::InvalidArgumentError("server config: drain_timeout is negative");
  }
  return CheckRanges({
      {"options_timeout", options_timeout, absl::Milliseconds(10), absl::Hours(24)},
      {"idle_timeout", idle_timeout, absl::Milliseconds(10), absl::Hours(24)},
      {"max_stream_duration", max_stream_duration, absl::Milliseconds(10), absl::Hours(24)},
      {"write_stall_timeout", write_stall_timeout, absl::Milliseconds(10), absl::Hours(24)},
      // A live source (a DJ set, a radio stream) may run for days; a week bounds what one client
      // holds a slot for.
      {"max_live_duration", max_live_duration, absl::Milliseconds(10), absl::Hours(7 * 24)},
  });
}

std::string ServerConfig::ToString() const {
  return absl::StrCat(                                                                     //
      "listen_address=", listen_address, "\n",                                             //
      "metrics_address=", metrics_address.empty() ? "(off)" : metrics_address, "\n",       //
      "http_address=", http_address.empty() ? "(off)" : http_address, "\n",                //
      "web_root=", web_root.empty() ? "(beside the binary)" : web_root, "\n",              //
      "http_cors_origin=", http_cors_origin.empty() ? "(none)" : http_cors_origin, "\n",   //
      "http_threads=", http_threads, "\n",                                                 //
      "model_dir=", model_dir.empty() ? "(none)" : model_dir, "\n",                        //
      "model_repository=", model_repository.empty() ? "(none)" : model_repository, "\n",   //
      "default_model=", default_model.empty() ? "(the only model)" : default_model, "\n",  //
      "model_poll_interval=", absl::FormatDuration(model_poll_interval), "\n",             //
      "max_model_bytes=", max_model_bytes, "\n",                                           //
      "tls_cert_file=", tls_cert_file.empty() ? "(plaintext)" : tls_cert_file, "\n",       //
      "tls_key_file=", tls_key_file, "\n",                                                 //
      "tls_client_ca_file=", tls_client_ca_file.empty() ? "(no mTLS)" : tls_client_ca_file,
      "\n",                                                                                  //
      "auth_tokens_file=", auth_tokens_file.empty() ? "(no auth)" : auth_tokens_file, "\n",  //
      "reflection=", reflection ? "true" : "false", "\n",                                    //
      scheduler.ToString(),                                                                  //
      "intra_op_threads=", intra_op_threads, "\n",                                           //
      "precision=", precision.empty() ? "(model config's, else fp32)" : precision, "\n",     //
      "featurize_threads=", featurize_threads, "\n",                                         //
      "min_codes_per_chunk=", min_codes_per_chunk, "\n",                                     //
      "max_active_streams=", max_active_streams, "\n",                                       //
      "max_queued_streams=", max_queued_streams, "\n",                                       //
      "max_streams_per_token=", max_streams_per_token, "\n",                                 //
      "outbox_messages=", outbox_messages, "\n",                                             //
      "drain_timeout=", absl::FormatDuration(drain_timeout), "\n",                           //
      "options_timeout=", absl::FormatDuration(options_timeout), "\n",                       //
      "idle_timeout=", absl::FormatDuration(idle_timeout), "\n",                             //
      "max_stream_duration=", absl::FormatDuration(max_stream_duration), "\n",               //
      "max_live_duration=", absl::FormatDuration(max_live_duration), "\n",                   //
      "write_stall_timeout=", absl::FormatDuration(write_stall_timeout), "\n",               //
      "max_pending_calls=", max_pending_calls, "\n",                                         //
      "max_message_bytes=", max_message_bytes, "\n",                                         //
      "max_audio_bytes=", max_audio_bytes, "\n",                                             //
      "max_audio_seconds=", max_audio_seconds, "\n",                                         //
      "max_decoded_samples=", max_decoded_samples, "\n",                                     //
      "max_music_frames=", max_music_frames, "\n",                                           //
      "max_buffered_bytes=", max_buffered_bytes, "\n");
}

}  // namespace bailando::service
