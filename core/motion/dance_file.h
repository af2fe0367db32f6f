// Writing an animation to the file its name asks for: .bvh (bvh_writer.h) or .glb
// (gltf_writer.h), atomically (no partial file on failure).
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

// The file's bytes in `format`.
absl::StatusOr<std::string> DanceFileBytes(DanceFileFormat format, const RestSkeleton& skeleton,
                                           const MotionFrames& motion, double fps);

absl::Status WriteDanceFile(const std::string& path, const RestSkeleton& skeleton,
                            const MotionFrames& motion, double fps);

}  // namespace bailando::motion
