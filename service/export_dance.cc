// ExportDance: validation and conversion (see export_dance.h).
#include "service/export_dance.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/motion/dance_file.h"
#include "core/motion/kinematics.h"
#include "core/motion/motion_cleanup.h"
#include "proto/bad_request.h"
#include "service/stream_options.h"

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
  const bool has_joints = !request.joints().empty();
  const bool has_codes = !request.codes_up().empty() || !request.codes_down().empty();
  if (has_joints == has_codes) {
    return Invalid("joints", has_joints ? "send joints or codes, not both"
                                        : "the request has neither joints nor codes");
  }
  if (has_joints) {
    const int64_t values = request.joints_size();
    if (values % kPoseChannels != 0) {
      return Invalid("joints", absl::StrCat("joints has ", values, " floats, not a multiple of ",
                                            kPoseChannels, " (frames x 24 joints x 3)"));
    }
    const int64_t frames = values / kPoseChannels;
    if (frames > max_frames) {
      return Invalid("joints", absl::StrCat(frames, " frames of joints exceed the limit of ",
                                            max_frames, " (8 x max_music_frames)"));
    }
    return absl::OkStatus();
  }
  if (request.codes_up_size() != request.codes_down_size()) {
    return Invalid("codes_down",
                   absl::StrCat("codes_up has ", request.codes_up_size(), " codes, codes_down ",
                                request.codes_down_size(), "; they must be equally long"));
  }
  if (request.codes_up_size() > max_frames / kFramesPerCode) {
    return Invalid("codes_up", absl::StrCat(request.codes_up_size(), " codes exceed the limit of ",
                                            max_frames / kFramesPerCode, " (max_music_frames)"));
  }
  absl::Status up = CheckCodes(request.codes_up(), "codes_up", model.codebook_size_up);
  if (!up.ok()) return up;
  return CheckCodes(request.codes_down(), "codes_down", model.codebook_size_down);
}

absl::StatusOr<v1::ExportDanceResponse> ExportDance(const DanceModel& model,
                                                    const v1::ExportDanceRequest& request) {
  std::vector<float> joints;  // (frames, 24, 3) world positions, metres
  if (!request.joints().empty()) {
    joints.assign(request.joints().begin(), request.joints().end());
  } else {
    DanceCodes codes;
    codes.up.assign(request.codes_up().begin(), request.codes_up().end());
    codes.down.assign(request.codes_down().begin(), request.codes_down().end());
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
  motion::MotionCleaner::Outputs outputs;
  outputs.rotations = true;
  motion::MotionCleaner cleaner(skeleton, CleanupFromProto(request.cleanup(), "cleanup").value(),
                                outputs, kDanceFps);
  absl::StatusOr<motion::CleanedMotion> cleaned = cleaner.Convert(joints, frames);
  if (!cleaned.ok()) {
    return absl::Status(cleaned.status().code(),
                        absl::StrCat("ExportDance: joints: ", cleaned.status().message()));
  }
  // The file's rotations, and the joints they are measured against (the cleaned ones).
  const motion::MotionFrames* animation = &*cleaned->rotations;
  joints = std::move(cleaned->joints);
  const motion::DanceFileFormat format = request.format() == v1::DANCE_FILE_FORMAT_BVH
                                             ? motion::DanceFileFormat::kBvh
                                             : motion::DanceFileFormat::kGlb;
  absl::StatusOr<std::string> bytes =
      motion::DanceFileBytes(format, skeleton, *animation, kDanceFps);
  if (!bytes.ok()) {
    return absl::Status(
        bytes.status().code(),
        absl::StrCat("ExportDance: writing the file failed: ", bytes.status().message()));
  }
  const motion::PositionError error =
      motion::MeasurePositionError(motion::ForwardKinematics(skeleton, *animation), joints);
  v1::ExportDanceResponse response;
  response.set_format(request.format());
  response.set_data(*std::move(bytes));
  response.set_num_frames(frames);
  response.set_fk_mean_error_mm(error.mean_mm);
  response.set_fk_max_error_mm(error.max_mm);
  return response;
}

}  // namespace bailando::service
