// The rest skeleton a dance is expressed on when it leaves the project as rotations (BVH, glTF,
// the stream's local rotations): the SMPL hierarchy (core/common/smpl_skeleton.h) in a T-pose,
// +y up, facing +z, the body's left = +x, with bone lengths fixed for a whole stream.
//
// Rest directions: SMPL's rest pose (SmplRestOffset) with the limbs straightened, so that the
// thigh and shin point exactly down (-y) and the upper arm, forearm and hand exactly sideways
// (+-x). Knees then bend about +x and elbows about -+y, which is what the inverse kinematics
// uses to read limb twist from the joints (kinematics.h).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/constants.h"

namespace bailando::motion {

// Unit rest direction of the bone from a joint's parent to the joint; (0, 0, 0) for the root.
Eigen::Vector3d RestDirection(int joint);

// 24 points or offsets, metres, all (0, 0, 0): Eigen leaves a default-constructed vector
// uninitialised.
std::array<Eigen::Vector3d, kNumJoints> ZeroJointVectors();

struct RestSkeleton {
  // Offset of each joint from its parent in the rest pose, metres; (0, 0, 0) for the root.
  std::array<Eigen::Vector3d, kNumJoints> offsets = ZeroJointVectors();

  // |offsets[joint]|: the length of the bone from the joint's parent to the joint, metres.
  double BoneLength(int joint) const { return offsets[joint].norm(); }
  // World rest positions with the root at the origin, metres.
  std::array<Eigen::Vector3d, kNumJoints> RestPositions() const;
};

// SMPL's canonical rest pose (SmplRestOffset) as a RestSkeleton: the body the synthetic corpus
// dances with (its limbs are not straightened as RestDirection's are).
const RestSkeleton& SmplRestSkeleton();

// The length of the bone from joint `child`'s parent to `child` in one frame of world positions
// ((24, 3) float32, metres), in double precision; NaN or infinity when a coordinate is not
// finite. Every measured bone length (the rest skeleton's estimate, the metrics' stretch) is
// this one.
double BoneLength(const float* frame, int child);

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
