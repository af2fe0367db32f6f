// The SMPL 24-joint skeleton: joint order and names, the kinematic tree, Bailando's split into
// upper and lower body, and a canonical rest pose. The one place every layer (model, corpus,
// motion, renderer, service) takes the skeleton from. Plain C++ only.
#pragma once

#include <array>
#include <utility>
#include <vector>

#include "core/common/constants.h"

namespace bailando {

// SMPL joint order (Bailando's data: 24 x 3 floats a frame).
enum SmplJoint : int {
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

// "pelvis", "left_hip", ... in SMPL order: the names every output format uses.
inline constexpr std::array<const char*, kNumJoints> kSmplJointNames = {
    "pelvis",     "left_hip",    "right_hip",    "spine1",      "left_knee",     "right_knee",
    "spine2",     "left_ankle",  "right_ankle",  "spine3",      "left_foot",     "right_foot",
    "neck",       "left_collar", "right_collar", "head",        "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist",   "right_wrist", "left_hand",     "right_hand",
};

// Parent of each joint; -1 for the pelvis. Every parent index is smaller than its child's, so a
// loop over joints in order visits parents first.
inline constexpr std::array<int, kNumJoints> kSmplParents = {
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};

// Bailando's body split (docs/bailando-model.md, "Data layout"): the upper-body VQ-VAE sees these
// 15 joints, the lower-body one the other 9 (root first), each in this order.
inline constexpr std::array<int, 15> kUpperBodyJoints = {3,  6,  9,  12, 13, 14, 15, 16,
                                                         17, 18, 19, 20, 21, 22, 23};
inline constexpr std::array<int, 9> kLowerBodyJoints = {0, 1, 2, 4, 5, 7, 8, 10, 11};

// The 23 (parent, child) pairs, in child order: the bones a renderer draws.
std::vector<std::pair<int, int>> SmplBones();

// Children of a joint, in joint order (empty for the hands, feet and head).
std::vector<int> SmplChildren(int joint);

// Which side a joint is on: +1 left, -1 right, 0 on the mid-line.
int JointSide(int joint);
// The joint on the other side (itself for mid-line joints). SMPL numbers each left joint
// directly before its right twin.
int MirrorJoint(int joint);

// The canonical rest pose: a T-pose, +y up, facing +z, the body's left = +x. Offset of a joint
// from its parent in metres (zero for the root), for an adult of about 1.70 m with SMPL's
// proportions; left and right are mirror images. Its directions define the rest orientation of
// every bone (core/motion); its lengths are the corpus's body.
std::array<double, 3> SmplRestOffset(int joint);

}  // namespace bailando
