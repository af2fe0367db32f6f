// The project's one forward kinematics: joint positions from local rotations on rest offsets,
// for any rotation type (kinematics.h's quaternions, the corpus's Euler-angle matrices).
#pragma once

#include <Eigen/Core>
#include <array>

#include "core/common/constants.h"
#include "core/common/smpl_skeleton.h"

namespace bailando::motion {

// World positions of the 24 joints (metres), by kinematics.h's convention:
//   R_world[root] = R_local[root],  R_world[j] = R_world[parent(j)] * R_local[j],
//   p[root] = root_position,        p[j] = p[parent(j)] + R_world[parent(j)] * offsets[j].
// `Rotation` is anything Eigen multiplies by another of its kind and by an Eigen::Vector3d:
// Eigen::Quaterniond (unit) or Eigen::Matrix3d (orthonormal). offsets[0] is not read.
template <typename Rotation>
std::array<Eigen::Vector3d, kNumJoints> JointPositions(
    const Eigen::Vector3d& root_position, const std::array<Rotation, kNumJoints>& local_rotations,
    const std::array<Eigen::Vector3d, kNumJoints>& offsets) {
  std::array<Eigen::Vector3d, kNumJoints> position;
  std::array<Rotation, kNumJoints> world;
  position[0] = root_position;
  world[0] = local_rotations[0];
  for (int j = 1; j < kNumJoints; ++j) {
    const int parent = kSmplParents[j];
    position[j] = position[parent] + world[parent] * offsets[j];
    world[j] = world[parent] * local_rotations[j];
  }
  return position;
}

}  // namespace bailando::motion
