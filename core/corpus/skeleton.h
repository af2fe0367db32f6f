// The corpus's body on the SMPL skeleton (core/common/smpl_skeleton.h): rest offsets, joint limits
// and Euler-angle forward kinematics for the procedural choreography.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "core/common/smpl_skeleton.h"
#include "core/corpus/geometry.h"

namespace bailando::corpus {

// SmplRestOffset(joint) as a Vec3: the corpus dances with the canonical rest body.
Vec3 RestOffset(int joint);
// |RestOffset(j)|: the constant length of the bone from the parent to j, metres (0 for the root).
double BoneLength(int joint);

// Height of a foot joint's centre above the sole when the foot is flat on the floor, metres:
// used to keep the feet on (not under) the floor. Zero for joints that are not ankles or feet.
double SoleHeight(int joint);

// Per-axis range of a joint's Euler angles (radians, convention of EulerToMatrix). The root's
// range bounds its pitch and roll; its yaw is free (turns accumulate).
struct JointLimit {
  Vec3 min;
  Vec3 max;
};
const JointLimit& JointLimits(int joint);

// A body configuration: root position (metres, world) and one Euler triple per joint (radians);
// euler[0] is the root's world orientation, euler[j] the rotation of j relative to its parent.
struct SkeletonPose {
  Vec3 root_position;
  std::array<Vec3, kNumJoints> euler{};
};

// Clamps every joint (and the root's pitch and roll) into JointLimits.
SkeletonPose ClampToLimits(const SkeletonPose& pose);
bool WithinLimits(const SkeletonPose& pose, double tolerance_radians = 1e-9);

// World positions of the 24 joints, metres. Bone lengths equal BoneLength() up to rounding.
std::array<Vec3, kNumJoints> ForwardKinematics(const SkeletonPose& pose);

}  // namespace bailando::corpus
