// The SMPL 24-joint skeleton: joint order, names, kinematic tree, rest offsets (metres), joint
// limits and forward kinematics. Plain C++ types only, so service/ and the preview renderer can
// include it.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "core/corpus/geometry.h"

namespace bailando::corpus {

inline constexpr int kNumJoints = 24;

// SMPL joint order (as in Bailando's data: 24 x 3 floats a frame).
enum Joint : int {
  kPelvis = 0,
  kLeftHip,
  kRightHip,
  kSpine1,
  kLeftKnee,
  kRightKnee,
  kSpine2,
  kLeftAnkle,
  kRightAnkle,
  kSpine3,
  kLeftFoot,
  kRightFoot,
  kNeck,
  kLeftCollar,
  kRightCollar,
  kHead,
  kLeftShoulder,
  kRightShoulder,
  kLeftElbow,
  kRightElbow,
  kLeftWrist,
  kRightWrist,
  kLeftHand,
  kRightHand,
};

// "pelvis", "left_hip", ... in SMPL order.
const std::array<const char*, kNumJoints>& JointNames();
// Parent of each joint; -1 for the pelvis (root). Every parent index is smaller than its child's.
const std::array<int, kNumJoints>& JointParents();
// The 23 (parent, child) pairs, in child order: what a renderer draws.
std::vector<std::pair<int, int>> Bones();
// Which side a joint is on: +1 left, -1 right, 0 on the mid-line (renderers colour by it).
int JointSide(int joint);
// The joint on the other side (itself for mid-line joints).
int MirrorJoint(int joint);

// Offset of a joint from its parent in the rest pose (T-pose, y up, facing +z, the body's left =
// +x), metres; zero for the root. Proportions of a ~1.70 m adult; left and right are mirror images.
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
