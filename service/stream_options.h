// A stream's effective options: the client's GenerateOptions checked against the loaded model and
// the server's limits, with defaults filled in. Also the validation of feature frames.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "bailando/v1/dance.pb.h"
#include "core/generation/dance_model.h"

namespace bailando::service {

struct StreamOptions {
  v1::InputKind input = v1::INPUT_KIND_FEATURES;
  SessionOptions session;  // start codes always set (resolved from the model's defaults)
  bool low_latency = false;
  bool omit_joints = false;
  bool omit_codes = false;
  bool rotations = false;             // also send local rotations + root positions (core/motion)
  int64_t declared_music_frames = 0;  // 0 = not declared
};

// INVALID_ARGUMENT naming the field, its value and the allowed range. `audio_rpc`: the request
// came through GenerateFromAudio (input kind implied).
absl::StatusOr<StreamOptions> ResolveStreamOptions(const v1::GenerateOptions& options,
                                                   const ModelInfo& model, int64_t max_music_frames,
                                                   bool audio_rpc);

// Checks one FeatureFrames message: a non-zero multiple of kMusicFeatureDim finite floats.
// `message_index` and `first_frame` (the stream's frame index of its first row) only make the
// error message precise.
absl::Status ValidateFeatureFrames(absl::Span<const float> values, int64_t message_index,
                                   int64_t first_frame);

}  // namespace bailando::service
