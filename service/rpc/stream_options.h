// A stream's effective options: the client's GenerateOptions checked against the loaded model and
// the server's limits, with defaults filled in. Also the validation of feature frames.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "bailando/v1/dance.pb.h"
#include "core/audio/live_features.h"
#include "core/generation/dance_model.h"
#include "core/motion/motion_cleanup.h"

namespace bailando::service {

struct StreamOptions {
  v1::InputKind input = v1::INPUT_KIND_FEATURES;
  SessionOptions session;  // start codes always set (resolved from the model's defaults)
  bool low_latency = false;
  bool omit_joints = false;
  bool omit_codes = false;
  bool rotations = false;  // also send local rotations + root positions (core/motion)
  motion::MotionCleanup cleanup = motion::MotionCleanup::kNone;  // output.cleanup
  bool foot_contacts = false;                                    // also send foot contacts
  int64_t declared_music_frames = 0;                             // 0 = not declared
  PcmFormat pcm;  // INPUT_KIND_PCM only: the layout of the samples
  bool live() const { return input == v1::INPUT_KIND_PCM; }
};

// The live front end's format check (ValidatePcmFormat, live_features.h: InvalidArgument naming
// "pcm.<field>" in its field payload, core/common/field_error.h), injected so that this library
// does not link the DSP (service/model_backend.h).
using PcmFormatValidator = std::function<absl::Status(const PcmFormat& format)>;

// INVALID_ARGUMENT naming the field, its value and the allowed range. `audio_rpc`: the request
// came through GenerateFromAudio (input kind implied: audio). INPUT_KIND_PCM needs options.pcm,
// checked by `validate_pcm` (UNIMPLEMENTED when the server has no live front end, i.e. it is
// empty).
absl::StatusOr<StreamOptions> ResolveStreamOptions(const v1::GenerateOptions& options,
                                                   const ModelInfo& model, int64_t max_music_frames,
                                                   bool audio_rpc,
                                                   const PcmFormatValidator& validate_pcm);

// A MotionCleanup from the API (UNSPECIFIED = NONE); INVALID_ARGUMENT naming `field` (e.g.
// "options.output.cleanup") for a value the enum does not have.
absl::StatusOr<motion::MotionCleanup> CleanupFromProto(int value, const char* field);
v1::MotionCleanup CleanupToProto(motion::MotionCleanup cleanup);

// Checks one FeatureFrames message: a non-zero multiple of kMusicFeatureDim finite floats.
// `message_index` and `first_frame` (the stream's frame index of its first row) only make the
// error message precise.
absl::Status ValidateFeatureFrames(absl::Span<const float> values, int64_t message_index,
                                   int64_t first_frame);

}  // namespace bailando::service
