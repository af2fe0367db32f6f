// Format selection and atomic writing of dance files (see dance_file.h).
#include "core/motion/dance_file.h"

#include <algorithm>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "core/motion/bvh_writer.h"
#include "core/motion/gltf_writer.h"

namespace bailando::motion {

absl::StatusOr<DanceFileFormat> DanceFileFormatFromPath(const std::string& path) {
  const std::string lower = absl::AsciiStrToLower(path);
  if (absl::EndsWith(lower, ".bvh")) return DanceFileFormat::kBvh;
  if (absl::EndsWith(lower, ".glb")) return DanceFileFormat::kGlb;
  return absl::InvalidArgumentError(
      absl::StrCat(path, ": unknown dance file type (expected .bvh or .glb)"));
}

const char* DanceFileFormatName(DanceFileFormat format) {
  return format == DanceFileFormat::kBvh ? "bvh" : "glb";
}

double FloorHeight(const RestSkeleton& skeleton) {
  double lowest = 0;
  for (const Eigen::Vector3d& p : skeleton.RestPositions()) lowest = std::min(lowest, p[1]);
  return -lowest;
}

MotionFrames LiftedToFloor(const RestSkeleton& skeleton, MotionFrames motion) {
  const float lift = static_cast<float>(FloorHeight(skeleton));
  for (int64_t f = 0; f < motion.num_frames; ++f) motion.root_positions[f * 3 + 1] += lift;
  return motion;
}

absl::StatusOr<std::string> DanceFileBytes(DanceFileFormat format, const RestSkeleton& skeleton,
                                           const MotionFrames& motion, double fps) {
  const MotionFrames lifted = LiftedToFloor(skeleton, motion);
  if (format == DanceFileFormat::kBvh) return BvhText(skeleton, lifted, fps);
  return GlbBytes(skeleton, lifted, fps);
}

absl::Status WriteDanceFile(const std::string& path, const RestSkeleton& skeleton,
                            const MotionFrames& motion, double fps) {
  ASSIGN_OR_RETURN(const DanceFileFormat format, DanceFileFormatFromPath(path));
  ASSIGN_OR_RETURN(const std::string bytes, DanceFileBytes(format, skeleton, motion, fps));
  return WriteFileAtomically(path, bytes);
}

absl::StatusOr<DanceAnimation> AnimateJoints(const RestSkeleton& skeleton, MotionCleanup cleanup,
                                             absl::Span<const float> joints, int64_t frames,
                                             double fps, bool foot_contacts) {
  MotionCleaner::Outputs outputs;
  outputs.rotations = true;
  outputs.foot_contacts = foot_contacts;
  MotionCleaner cleaner(skeleton, cleanup, outputs, fps);
  absl::StatusOr<CleanedMotion> cleaned = cleaner.Convert(joints, frames);
  if (!cleaned.ok()) return cleaned.status();
  DanceAnimation animation;
  animation.cleaned = *std::move(cleaned);
  animation.fk_error = MeasurePositionError(ForwardKinematics(skeleton, animation.rotations()),
                                            animation.cleaned.joints);
  return animation;
}

}  // namespace bailando::motion
