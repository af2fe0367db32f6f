// Writing an animation to the file its name asks for: .bvh (bvh_writer.h) or .glb
// (gltf_writer.h), atomically (no partial file on failure). Files stand on the floor: the model's
// dances start with the pelvis at the origin, so the root is lifted by the rest pose's pelvis
// height (the lowest rest joint then touches y = 0 when the dancer stands as in the rest pose);
// the stream and the joints .npy keep the model's frame.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/motion/kinematics.h"
#include "core/motion/motion_cleanup.h"

namespace bailando::motion {

enum class DanceFileFormat { kBvh, kGlb };

// From the extension (case-insensitive); INVALID_ARGUMENT naming the path otherwise.
absl::StatusOr<DanceFileFormat> DanceFileFormatFromPath(const std::string& path);
const char* DanceFileFormatName(DanceFileFormat format);  // "bvh", "glb"

// How far the pelvis sits above the lowest joint in the rest pose, metres.
double FloorHeight(const RestSkeleton& skeleton);
// `motion` with its root lifted by FloorHeight: what the files contain.
MotionFrames LiftedToFloor(const RestSkeleton& skeleton, MotionFrames motion);

// The file's bytes in `format` (the motion lifted to the floor).
absl::StatusOr<std::string> DanceFileBytes(DanceFileFormat format, const RestSkeleton& skeleton,
                                           const MotionFrames& motion, double fps);

absl::Status WriteDanceFile(const std::string& path, const RestSkeleton& skeleton,
                            const MotionFrames& motion, double fps);

// A dance made ready for its files, the one pipeline under `bailando export` and the ExportDance
// RPC: the joints cleaned as asked (motion_cleanup.h), their rotations on `skeleton`, and how far
// forward kinematics of those rotations lands from the cleaned joints.
struct DanceAnimation {
  CleanedMotion cleaned;   // cleaned.rotations is always set
  PositionError fk_error;  // FK(cleaned.rotations) vs cleaned.joints, before the lift to the floor
  const MotionFrames& rotations() const { return *cleaned.rotations; }
};
// joints: (frames, 24, 3) world metres at `fps`. With `foot_contacts`, cleaned.foot_contacts too.
absl::StatusOr<DanceAnimation> AnimateJoints(const RestSkeleton& skeleton, MotionCleanup cleanup,
                                             absl::Span<const float> joints, int64_t frames,
                                             double fps, bool foot_contacts);

}  // namespace bailando::motion
