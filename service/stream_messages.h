// Builds the proto messages a generation stream sends: header, motion chunks, summary parts.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "bailando/v1/dance.pb.h"
#include "core/common/smpl_skeleton.h"
#include "core/generation/dance_model.h"
#include "service/stream_options.h"

namespace bailando::service {

v1::StreamHeader MakeStreamHeader(const ModelInfo& model, const StreamOptions& options,
                                  int64_t expected_frames);

// Fills `out` from a decoder chunk, leaving out joints or codes as the options ask.
void FillMotionChunk(const StreamingDecoder::Chunk& chunk, const StreamOptions& options,
                     int64_t frames_per_code, v1::MotionChunk* out);

// Appends the times (seconds) of the frames of `frames` ((n, 438), starting at stream frame
// `first_frame`) whose beat column is set.
void AppendBeatTimes(absl::Span<const float> frames, int64_t first_frame,
                     std::vector<double>* times);

}  // namespace bailando::service
