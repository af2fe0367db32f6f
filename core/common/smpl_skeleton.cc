// SMPL skeleton tables.
#include "core/common/smpl_skeleton.h"

#include <string>

namespace bailando {
namespace {

// Left-side and mid-line offsets in metres; right-side joints mirror their left twin (x negated).
// Round figures chosen to match SMPL's proportions (pelvis ~0.91 m above the floor standing).
constexpr double kRestOffsets[kNumJoints][3] = {
    {0, 0, 0},                 // pelvis (root)
    {0.070, -0.090, -0.005},   // left_hip
    {-0.070, -0.090, -0.005},  // right_hip
    {0.0, 0.115, -0.025},      // spine1
    {0.035, -0.360, 0.0},      // left_knee: thigh 0.362
    {-0.035, -0.360, 0.0},     // right_knee
    {0.0, 0.135, 0.025},       // spine2
    {-0.012, -0.385, -0.035},  // left_ankle: shin 0.387
    {0.012, -0.385, -0.035},   // right_ankle
    {0.0, 0.055, 0.003},       // spine3
    {0.040, -0.062, 0.120},    // left_foot (ball of the foot)
    {-0.040, -0.062, 0.120},   // right_foot
    {0.0, 0.215, -0.030},      // neck
    {0.072, 0.115, -0.020},    // left_collar
    {-0.072, 0.115, -0.020},   // right_collar
    {0.0, 0.090, 0.050},       // head
    {0.120, 0.045, -0.010},    // left_shoulder
    {-0.120, 0.045, -0.010},   // right_shoulder
    {0.255, -0.015, -0.020},   // left_elbow: upper arm 0.256
    {-0.255, -0.015, -0.020},  // right_elbow
    {0.260, 0.010, -0.005},    // left_wrist: forearm 0.260
    {-0.260, 0.010, -0.005},   // right_wrist
    {0.085, -0.010, -0.012},   // left_hand
    {-0.085, -0.010, -0.012},  // right_hand
};

}  // namespace

std::vector<std::pair<int, int>> SmplBones() {
  std::vector<std::pair<int, int>> bones;
  for (int j = 1; j < kNumJoints; ++j) bones.emplace_back(kSmplParents[j], j);
  return bones;
}

std::vector<int> SmplChildren(int joint) {
  std::vector<int> children;
  for (int j = joint + 1; j < kNumJoints; ++j) {
    if (kSmplParents[j] == joint) children.push_back(j);
  }
  return children;
}

int JointSide(int joint) {
  const std::string name = kSmplJointNames[joint];
  if (name.rfind("left_", 0) == 0) return 1;
  if (name.rfind("right_", 0) == 0) return -1;
  return 0;
}

int MirrorJoint(int joint) {
  switch (JointSide(joint)) {
    case 1:
      return joint + 1;
    case -1:
      return joint - 1;
    default:
      return joint;
  }
}

std::array<double, 3> SmplRestOffset(int joint) {
  const double* o = kRestOffsets[joint];
  return {o[0], o[1], o[2]};
}

}  // namespace bailando
