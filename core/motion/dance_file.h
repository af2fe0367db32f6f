// Writing an animation to the file its name asks for: .bvh (bvh_writer.h) or .glb
// (gltf_writer.h), atomically (no partial file on failure). Files stand on the floor: the model's
// dances start with the pelvis at the origin, so the root is lifted by the rest pose's pelvis
// height (the lowest rest joint then touches y = 0 when the dancer stands as in the rest pose);
// the stream and the joints .npy keep the model's frame.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/kinematics.h"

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

}  // namespace bailando::motion
