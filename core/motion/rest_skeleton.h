// The rest skeleton a dance is expressed on when it leaves the project as rotations (BVH, glTF,
// the stream's local rotations): the SMPL hierarchy (core/common/smpl_skeleton.h) in a T-pose,
// +y up, facing +z, the body's left = +x, with bone lengths fixed for a whole stream.
//
// Rest directions: SMPL's rest pose (SmplRestOffset) with the limbs straightened, so that the
// thigh and shin point exactly down (-y) and the upper arm, forearm and hand exactly sideways
// (+-x). Knees then bend about +x and elbows about -+y, which is what the inverse kinematics
// uses to read limb twist from the joints (kinematics.h).
#pragma once

#include <array>
#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/constants.h"

namespace bailando::motion {

using Vec3d = std::array<double, 3>;

// Unit rest direction of the bone from a joint's parent to the joint; (0, 0, 0) for the root.
Vec3d RestDirection(int joint);

struct RestSkeleton {
  // Offset of each joint from its parent in the rest pose, metres; (0, 0, 0) for the root.
  std::array<Vec3d, kNumJoints> offsets{};

  double BoneLength(int joint) const;
  // World rest positions with the root at the origin, metres.
  std::array<Vec3d, kNumJoints> RestPositions() const;
};

// The canonical directions with these bone lengths (metres; lengths[0] is ignored).
RestSkeleton MakeRestSkeleton(const std::array<double, kNumJoints>& lengths);

// Bones shorter than this (metres) in a joint sequence are an error: their direction, and so the
// rotation of their parent, is undefined.
inline constexpr double kMinBoneLength = 1e-4;

// The median length of every bone over the frames of `joints` ((frames, 24, 3) world positions,
// metres): the skeleton of a clip that comes without one. Fails (INVALID_ARGUMENT) on no frames,
// non-finite values or a median bone shorter than kMinBoneLength, naming the bone.
absl::StatusOr<RestSkeleton> EstimateRestSkeleton(absl::Span<const float> joints, int64_t frames);

}  // namespace bailando::motion
