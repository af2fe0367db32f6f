// Option resolution and input validation for generation streams.
#include "service/rpc/stream_options.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/common/field_error.h"
#include "core/common/status_macros.h"
#include "proto/bad_request.h"

namespace bailando::service {
namespace {

// A core validator's error about a field of the options (ValidateSampling's "top_p", the live
// front end's "pcm.channels"): the field and the message are prefixed with "options.", and an
// INVALID_ARGUMENT names its field in the BadRequest details from the status's payload
// (core/common/field_error.h), not from the message.
absl::Status OptionsFieldError(const absl::Status& status) {
  const std::string message = absl::StrCat("options.", status.message());
  if (status.code() != absl::StatusCode::kInvalidArgument)
    return absl::Status(status.code(), message);
  const std::optional<std::string> field = ErrorField(status);
  return rpc::InvalidFieldError(field.has_value() ? absl::StrCat("options.", *field) : "options",
                                message);
}

// A seed for a sampled stream that did not choose one: 64 bits from the system's entropy source.
uint64_t DrawSeed() {
  std::random_device entropy;
  return (static_cast<uint64_t>(entropy()) << 32) ^ static_cast<uint64_t>(entropy());
}

// options.pcm -> the front end's PcmFormat: the encoding must be set (the proto's 0 is "unset");
// the rate and channel ranges are the front end's own check.
absl::StatusOr<PcmFormat> ResolvePcmFormat(const v1::PcmFormat& pcm,
                                           const PcmFormatValidator& validate_pcm) {
  PcmFormat format;
  format.sample_rate_hz = pcm.sample_rate_hz();
  format.channels = pcm.channels();
  switch (pcm.encoding()) {
    case v1::PCM_ENCODING_S16LE:
      format.encoding = PcmEncoding::kS16Le;
      break;
    case v1::PCM_ENCODING_F32LE:
      format.encoding = PcmEncoding::kF32Le;
      break;
    default:
      return rpc::InvalidFieldError(
          "options.pcm.encoding",
          absl::StrCat("options.pcm.encoding = ", pcm.encoding(),
                       ": must be PCM_ENCODING_S16LE (1) or PCM_ENCODING_F32LE (2)"));
  }
  if (!validate_pcm) {
    return absl::UnimplementedError("INPUT_KIND_PCM: this server has no live front end");
  }
  if (absl::Status valid = validate_pcm(format); !valid.ok()) return OptionsFieldError(valid);
  return format;
}

}  // namespace

absl::StatusOr<StreamOptions> ResolveStreamOptions(const v1::GenerateOptions& options,
                                                   const ModelInfo& model, int64_t max_music_frames,
                                                   bool audio_rpc,
                                                   const PcmFormatValidator& validate_pcm) {
  StreamOptions out;
  if (audio_rpc) {
    out.input = v1::INPUT_KIND_AUDIO;  // a whole file, whatever options.input says
  } else if (options.input() == v1::INPUT_KIND_AUDIO ||
             options.input() == v1::INPUT_KIND_FEATURES || options.input() == v1::INPUT_KIND_PCM) {
    out.input = options.input();
  } else {
    return rpc::InvalidFieldError(
        "options.input",
        absl::StrCat(
            "options.input = ", options.input(),
            ": must be INPUT_KIND_AUDIO (1), INPUT_KIND_FEATURES (2) or INPUT_KIND_PCM (3)"));
  }
  if (out.input == v1::INPUT_KIND_PCM) {
    if (!options.has_pcm()) {
      return rpc::InvalidFieldError(
          "options.pcm",
          "options.pcm is required with INPUT_KIND_PCM (sample_rate_hz, channels, encoding)");
    }
    absl::StatusOr<PcmFormat> format = ResolvePcmFormat(options.pcm(), validate_pcm);
    if (!format.ok()) return format.status();
    out.pcm = *format;
  } else if (options.has_pcm()) {
    return rpc::InvalidFieldError(
        "options.pcm",
        absl::StrCat("options.pcm is for INPUT_KIND_PCM only (this stream's input is ",
                     v1::InputKind_Name(out.input), ")"));
  }
  out.session.start_up =
      options.has_start_code_up() ? options.start_code_up() : model.default_start_up;
  out.session.start_down =
      options.has_start_code_down() ? options.start_code_down() : model.default_start_down;
  if (*out.session.start_up < 0 || *out.session.start_up >= model.codebook_size_up) {
    return rpc::InvalidFieldError("options.start_code_up",
                                  absl::StrCat("options.start_code_up = ", *out.session.start_up,
                                               " is outside [0, ", model.codebook_size_up, ")"));
  }
  if (*out.session.start_down < 0 || *out.session.start_down >= model.codebook_size_down) {
    return rpc::InvalidFieldError(
        "options.start_code_down",
        absl::StrCat("options.start_code_down = ", *out.session.start_down, " is outside [0, ",
                     model.codebook_size_down, ")"));
  }
  // block_size - 1 is the reference's default window again (dance_model.h accepts it).
  const int64_t max_shift = model.block_size - 1;
  if (options.shift() < 0 || options.shift() > max_shift) {
    return rpc::InvalidFieldError(
        "options.shift", absl::StrCat("options.shift = ", options.shift(), " is outside [0, ",
                                      max_shift, "] (0 = the default sliding window)"));
  }
  out.session.shift = options.shift();
  switch (options.latency_mode()) {
    case v1::LATENCY_MODE_UNSPECIFIED:
    case v1::LATENCY_MODE_EXACT:
      out.low_latency = false;
      break;
    case v1::LATENCY_MODE_LOW:
      out.low_latency = true;
      break;
    default:
      return rpc::InvalidFieldError(
          "options.latency_mode",
          absl::StrCat("options.latency_mode = ", options.latency_mode(), " is not a LatencyMode"));
  }
  out.session.sampling.temperature = options.temperature();
  out.session.sampling.top_k = options.top_k();
  out.session.sampling.top_p = options.has_top_p() ? options.top_p() : 1.0;
  // An unset seed of a sampled stream is drawn here and reported in the header (greedy: no draws).
  if (options.has_seed()) {
    out.session.sampling.seed = options.seed();
  } else if (options.temperature() > 0) {
    out.session.sampling.seed = DrawSeed();
  }
  if (absl::Status sampling = ValidateSampling(
          out.session.sampling, std::min(model.codebook_size_up, model.codebook_size_down));
      !sampling.ok()) {
    return OptionsFieldError(sampling);
  }
  out.omit_joints = options.output().omit_joints();
  out.omit_codes = options.output().omit_codes();
  out.rotations = options.output().rotations();
  ASSIGN_OR_RETURN(out.cleanup,
                   CleanupFromProto(options.output().cleanup(), "options.output.cleanup"));
  out.foot_contacts = options.output().foot_contacts();
  if (options.music_frames() != 0) {
    if (out.input != v1::INPUT_KIND_FEATURES) {
      return rpc::InvalidFieldError(
          "options.music_frames",
          out.input == v1::INPUT_KIND_PCM
              ? "options.music_frames is for feature input only (a live stream's length is not "
                "known: it runs until the client half-closes)"
              : "options.music_frames is for feature input only (audio's length is known once "
                "decoded)");
    }
    if (options.music_frames() < 2 || options.music_frames() > max_music_frames) {
      return rpc::InvalidFieldError("options.music_frames",
                                    absl::StrCat("options.music_frames = ", options.music_frames(),
                                                 " is outside [2, ", max_music_frames, "]"));
    }
  }
  out.declared_music_frames = options.music_frames();
  return out;
}

absl::StatusOr<motion::MotionCleanup> CleanupFromProto(int value, const char* field) {
  switch (value) {
    case v1::MOTION_CLEANUP_UNSPECIFIED:
    case v1::MOTION_CLEANUP_NONE:
      return motion::MotionCleanup::kNone;
    case v1::MOTION_CLEANUP_RIGID:
      return motion::MotionCleanup::kRigid;
    case v1::MOTION_CLEANUP_FOOT_LOCK:
      return motion::MotionCleanup::kFootLock;
    default:
      return rpc::InvalidFieldError(
          field,
          absl::StrCat(field, " = ", value,
                       " is not a MotionCleanup (MOTION_CLEANUP_NONE, _RIGID or _FOOT_LOCK)"));
  }
}

v1::MotionCleanup CleanupToProto(motion::MotionCleanup cleanup) {
  switch (cleanup) {
    case motion::MotionCleanup::kNone:
      return v1::MOTION_CLEANUP_NONE;
    case motion::MotionCleanup::kRigid:
      return v1::MOTION_CLEANUP_RIGID;
    case motion::MotionCleanup::kFootLock:
      return v1::MOTION_CLEANUP_FOOT_LOCK;
  }
  return v1::MOTION_CLEANUP_NONE;
}

absl::Status ValidateFeatureFrames(absl::Span<const float> values, int64_t message_index,
                                   int64_t first_frame) {
  if (values.empty() || values.size() % kMusicFeatureDim != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("feature message ", message_index, ": ", values.size(),
                     " floats is not a positive multiple of ", kMusicFeatureDim,
                     " (one music frame = ", kMusicFeatureDim, " floats)"));
  }
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("feature message ", message_index, ": music frame ",
                       first_frame + static_cast<int64_t>(i / kMusicFeatureDim), ", column ",
                       i % kMusicFeatureDim, " is ", values[i], " (features must be finite)"));
    }
  }
  return absl::OkStatus();
}

}  // namespace bailando::service
