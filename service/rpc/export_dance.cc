// ExportDance: validation and conversion (see export_dance.h).
#include "service/rpc/export_dance.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/status_macros.h"
#include "core/motion/dance_file.h"
#include "core/motion/kinematics.h"
#include "core/motion/motion_cleanup.h"
#include "proto/bad_request.h"
#include "service/rpc/stream_options.h"

namespace bailando::service {
namespace {

// INVALID_ARGUMENT naming the request's `field` (also as a google.rpc.BadRequest).
absl::Status Invalid(const char* field, const std::string& message) {
  return rpc::InvalidFieldError(field, absl::StrCat("ExportDance: ", message));
}

absl::Status CheckCodes(const google::protobuf::RepeatedField<int32_t>& codes, const char* field,
                        int64_t codebook_size) {
  for (int i = 0; i < codes.size(); ++i) {
    if (codes[i] < 0 || codes[i] >= codebook_size) {
      return Invalid(field, absl::StrCat(field, "[", i, "] = ", codes[i], " is outside [0, ",
                                         codebook_size, ")"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateExportRequest(const v1::ExportDanceRequest& request, const ModelInfo& model,
                                   int64_t max_frames) {
  if (request.format() != v1::DANCE_FILE_FORMAT_BVH &&
      request.format() != v1::DANCE_FILE_FORMAT_GLB) {
    return Invalid("format",
                   absl::StrCat("format = ", request.format(),
                                " is not DANCE_FILE_FORMAT_BVH or DANCE_FILE_FORMAT_GLB"));
  }
  if (absl::Status cleanup = CleanupFromProto(request.cleanup(), "cleanup").status();
      !cleanup.ok()) {
    return Invalid("cleanup", std::string(cleanup.message()));
  }
  switch (request.dance_case()) {
    case v1::ExportDanceRequest::kJoints: {
      const int64_t values = request.joints().values_size();
      if (values == 0 || values % kPoseChannels != 0) {
        return Invalid("joints.values",
                       absl::StrCat("joints has ", values, " floats, not a positive multiple of ",
                                    kPoseChannels, " (frames x 24 joints x 3)"));
      }
      const int64_t frames = values / kPoseChannels;
      if (frames > max_frames) {
        return Invalid("joints.values",
                       absl::StrCat(frames, " frames of joints exceed the limit of ", max_frames,
                                    " (8 x max_music_frames)"));
      }
      return absl::OkStatus();
    }
    case v1::ExportDanceRequest::kCodes: {
      const v1::DanceCodes& codes = request.codes();
      if (codes.up_size() == 0 || codes.up_size() != codes.down_size()) {
        return Invalid("codes.down", absl::StrCat("codes.up has ", codes.up_size(),
                                                  " codes, codes.down ", codes.down_size(),
                                                  "; they must be equally long and not empty"));
      }
      if (codes.up_size() > max_frames / kFramesPerCode) {
        return Invalid("codes.up",
                       absl::StrCat(codes.up_size(), " codes exceed the limit of ",
                                    max_frames / kFramesPerCode, " (max_music_frames)"));
      }
      RETURN_IF_ERROR(CheckCodes(codes.up(), "codes.up", model.codebook_size_up));
      return CheckCodes(codes.down(), "codes.down", model.codebook_size_down);
    }
    case v1::ExportDanceRequest::DANCE_NOT_SET:
      break;
  }
  return Invalid("dance", "the request has neither joints nor codes (the `dance` oneof)");
}

absl::StatusOr<v1::ExportDanceResponse> ExportDance(const DanceModel& model,
                                                    const v1::ExportDanceRequest& request) {
  std::vector<float> joints;  // (frames, 24, 3) world positions, metres
  if (request.has_joints()) {
    joints.assign(request.joints().values().begin(), request.joints().values().end());
  } else {
    DanceCodes codes;
    codes.up.assign(request.codes().up().begin(), request.codes().up().end());
    codes.down.assign(request.codes().down().begin(), request.codes().down().end());
    absl::StatusOr<std::vector<float>> decoded = model.DecodeJoints(codes);
    if (!decoded.ok()) {
      return absl::Status(
          decoded.status().code(),
          absl::StrCat("ExportDance: decoding the codes failed: ", decoded.status().message()));
    }
    joints = *std::move(decoded);
  }
  const int64_t frames = static_cast<int64_t>(joints.size()) / kPoseChannels;
  const motion::RestSkeleton& skeleton = model.info().rest_skeleton;
  absl::StatusOr<motion::DanceAnimation> animation = motion::AnimateJoints(
      skeleton, CleanupFromProto(request.cleanup(), "cleanup").value(), joints, frames, kDanceFps,
      /*foot_contacts=*/false);
  if (!animation.ok()) {
    return absl::Status(animation.status().code(),
                        absl::StrCat("ExportDance: joints: ", animation.status().message()));
  }
  const motion::DanceFileFormat format = request.format() == v1::DANCE_FILE_FORMAT_BVH
                                             ? motion::DanceFileFormat::kBvh
                                             : motion::DanceFileFormat::kGlb;
  absl::StatusOr<std::string> bytes =
      motion::DanceFileBytes(format, skeleton, animation->rotations(), kDanceFps);
  if (!bytes.ok()) {
    return absl::Status(
        bytes.status().code(),
        absl::StrCat("ExportDance: writing the file failed: ", bytes.status().message()));
  }
  const motion::PositionError& error = animation->fk_error;
  v1::ExportDanceResponse response;
  response.set_format(request.format());
  response.set_data(*std::move(bytes));
  response.set_num_frames(frames);
  response.set_fk_mean_error_mm(error.mean_mm);
  response.set_fk_max_error_mm(error.max_mm);
  return response;
}

}  // namespace bailando::service
