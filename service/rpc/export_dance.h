// ExportDance: a dance (world joint positions, or codes the model decodes) -> a .bvh or .glb file
// on the model's rest skeleton, with the motion layer's inverse kinematics and writers
// (core/motion), exactly what `bailando export --model` writes.
#pragma once

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "bailando/v1/dance.pb.h"
#include "core/generation/dance_model.h"

namespace bailando::service {

// The quick checks, before any work (on the gRPC thread): a format, exactly one of joints and
// codes, sizes (joints a positive multiple of 24 x 3 floats, at most `max_frames` frames; codes
// of equal length, at most max_frames / 8, each in [0, codebook size)). INVALID_ARGUMENT naming
// the field otherwise.
absl::Status ValidateExportRequest(const v1::ExportDanceRequest& request, const ModelInfo& model,
                                   int64_t max_frames);

// The conversion (CPU work: the decode of codes, inverse kinematics, the writer). Expects a
// request ValidateExportRequest accepted; non-finite joints or degenerate bones are
// INVALID_ARGUMENT naming the frame.
absl::StatusOr<v1::ExportDanceResponse> ExportDance(const DanceModel& model,
                                                    const v1::ExportDanceRequest& request);

}  // namespace bailando::service
