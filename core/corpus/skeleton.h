// The corpus's body on the SMPL skeleton (core/common/smpl_skeleton.h): the Euler-angle convention,
// joint limits, and the forward kinematics of Euler poses (core/motion/forward_kinematics.h's) for
// the procedural choreography.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "core/common/smpl_skeleton.h"
#include "core/motion/rest_skeleton.h"

namespace bailando::corpus {

// The rotation matrices of the project's joint-angle convention: R = Ry(e.y) * Rx(e.x) * Rz(e.z),
// angles in radians about the parent's axes (y up, x to the body's left, z forward). For the
// root: yaw outermost, then pitch, roll.
Eigen::Matrix3d RotationX(double radians);
Eigen::Matrix3d RotationY(double radians);
Eigen::Matrix3d RotationZ(double radians);
Eigen::Matrix3d EulerToMatrix(const Eigen::Vector3d& euler);

// The corpus dances with SMPL's canonical rest body, motion::SmplRestSkeleton(): the length of
// the bone from the parent to j, metres (0 for the root).
double BoneLength(int joint);

// Height of a foot joint's centre above the sole when the foot is flat on the floor, metres:
// used to keep the feet on (not under) the floor. Zero for joints that are not ankles or feet.
double SoleHeight(int joint);

// Per-axis range of a joint's Euler angles (radians, convention of EulerToMatrix). The root's
// range bounds its pitch and roll; its yaw is free (turns accumulate).
struct JointLimit {
  Eigen::Vector3d min;
  Eigen::Vector3d max;
};
const JointLimit& JointLimits(int joint);

// A body configuration: root position (metres, world) and one Euler triple per joint (radians);
// euler[0] is the root's world orientation, euler[j] the rotation of j relative to its parent.
struct SkeletonPose {
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, kNumJoints> euler = motion::ZeroJointVectors();
};

// Clamps every joint (and the root's pitch and roll) into JointLimits.
SkeletonPose ClampToLimits(const SkeletonPose& pose);
bool WithinLimits(const SkeletonPose& pose, double tolerance_radians = 1e-9);

// World positions of the 24 joints, metres. Bone lengths equal BoneLength() up to rounding.
std::array<Eigen::Vector3d, kNumJoints> ForwardKinematics(const SkeletonPose& pose);

}  // namespace bailando::corpus
