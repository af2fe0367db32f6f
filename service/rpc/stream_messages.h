// Builds the proto messages a generation stream sends: header, motion chunks, summary parts.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "bailando/v1/dance.pb.h"
#include "core/common/smpl_skeleton.h"
#include "core/generation/dance_model.h"
#include "core/motion/kinematics.h"
#include "service/rpc/stream_options.h"

namespace bailando::service {

// live = true for PCM input; feature_delay_seconds is left to the caller (the front end knows it).
v1::StreamHeader MakeStreamHeader(const ModelInfo& model, const StreamOptions& options,
                                  int64_t expected_frames);

// The rest skeleton of a model's rotation outputs, as the API sends it.
void FillSkeleton(const motion::RestSkeleton& skeleton, v1::Skeleton* out);

// Fills `out` from a decoder chunk, leaving out joints or codes as the options ask. `cleaned`
// (the chunk's frames through the stream's motion::MotionCleaner), when not null, replaces the
// chunk's joints and adds the rotations and foot contacts it holds.
void FillMotionChunk(const StreamingDecoder::Chunk& chunk, const StreamOptions& options,
                     int64_t frames_per_code, const motion::CleanedMotion* cleaned,
                     v1::MotionChunk* out);

// Appends the times (seconds) of the frames of `frames` ((n, 438), starting at stream frame
// `first_frame`) whose beat column is set.
void AppendBeatTimes(absl::Span<const float> frames, int64_t first_frame,
                     std::vector<double>* times);

}  // namespace bailando::service
