// Continuity of a converted dance (see continuity.h).
#include "core/motion/continuity.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/common/smpl_skeleton.h"

namespace bailando::motion {

std::vector<int> BonesReadBy(int joint) {
  std::vector<int> bones = SmplChildren(joint);
  const bool limb =
      joint == kLeftHip || joint == kRightHip || joint == kLeftShoulder || joint == kRightShoulder;
  if (limb) bones.push_back(SmplChildren(bones[0])[0]);
  return bones;
}

std::vector<int> BonesDecidingLocalRotation(int joint) {
  std::vector<int> bones;
  for (int k = joint; k >= 0; k = kSmplParents[k]) {
    const std::vector<int> own = BonesReadBy(k);
    bones.insert(bones.end(), own.begin(), own.end());
  }
  return bones;
}

double ObservedBoneTurnDegrees(absl::Span<const float> joints, int64_t f, int joint) {
  const std::vector<int> bones = BonesDecidingLocalRotation(joint);
  // The bone parent(c) -> c in a frame (the difference taken in float, as the joints are).
  auto direction = [&](int64_t frame, int c) -> Eigen::Vector3d {
    const float* p = &joints[frame * kPoseChannels];
    return (Eigen::Map<const Eigen::Vector3f>(p + 3 * c) -
            Eigen::Map<const Eigen::Vector3f>(p + 3 * kSmplParents[c]))
        .cast<double>();
  };
  double worst = 0;
  for (int c : bones) {
    const Eigen::Vector3d a = direction(f - 1, c), b = direction(f, c);
    worst = std::max(worst, RadToDeg(std::atan2(a.cross(b).norm(), a.dot(b))));
  }
  return worst;
}

std::array<JointContinuity, kNumJoints> MeasureContinuity(const MotionFrames& motion,
                                                          absl::Span<const float> joints) {
  std::array<JointContinuity, kNumJoints> result{};
  if (joints.size() != static_cast<size_t>(motion.num_frames) * kPoseChannels) return result;
  for (int64_t f = 1; f < motion.num_frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      const double turn =
          RotationAngleDegrees(&motion.local_rotations[((f - 1) * kNumJoints + j) * 4],
                               &motion.local_rotations[(f * kNumJoints + j) * 4]);
      const double bones = ObservedBoneTurnDegrees(joints, f, j);
      JointContinuity& r = result[j];
      if (turn > r.max_turn_degrees) {
        r.max_turn_degrees = turn;
        r.max_turn_frame = f;
        r.bone_turn_at_max = bones;
      }
      if (bones <= kJumpDegrees) r.max_turn_without_jump = std::max(r.max_turn_without_jump, turn);
      const double excess = turn - AllowedTurnDegrees(bones);
      if (excess > 0) {
        ++r.frames_beyond_allowance;
        r.max_excess_degrees = std::max(r.max_excess_degrees, excess);
      }
    }
  }
  return result;
}

}  // namespace bailando::motion
