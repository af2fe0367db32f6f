// The corpus body: joint limits, sole heights and Euler forward kinematics on the SMPL rest pose.
#include "core/corpus/skeleton.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/motion/forward_kinematics.h"

namespace bailando::corpus {
namespace {

// The foot joint sits 2 cm above the sole; the ankle is higher by the foot bone's drop (6.2 cm).
constexpr double kFootJointSoleHeight = 0.020;

constexpr double kUnlimited = 1e9;

struct LimitDegrees {
  double min[3];
  double max[3];
};

// Left-side and mid-line limits in degrees (x, y, z of EulerToMatrix). Signs: hip x < 0 swings the
// leg forward, knee x > 0 bends it, spine x > 0 leans forward, shoulder z > 0 raises the left arm,
// left elbow y < 0 bends the forearm forward. Right-side limits mirror these (y and z negated).
constexpr LimitDegrees kLimitDegrees[kNumJoints] = {
    {{-45, -kUnlimited, -30}, {45, kUnlimited, 30}},  // pelvis: pitch and roll only
    {{-110, -40, -25}, {35, 40, 50}},                 // left_hip
    {{}, {}},                                         // right_hip (mirrored)
    {{-25, -35, -25}, {40, 35, 25}},                  // spine1
    {{0, -5, -5}, {150, 5, 5}},                       // left_knee
    {{}, {}},                                         // right_knee
    {{-25, -35, -25}, {40, 35, 25}},                  // spine2
    {{-30, -20, -20}, {50, 20, 20}},                  // left_ankle
    {{}, {}},                                         // right_ankle
    {{-25, -35, -25}, {40, 35, 25}},                  // spine3
    {{-30, -5, -5}, {30, 5, 5}},                      // left_foot
    {{}, {}},                                         // right_foot
    {{-40, -60, -35}, {50, 60, 35}},                  // neck
    {{-15, -20, -15}, {15, 20, 30}},                  // left_collar
    {{}, {}},                                         // right_collar
    {{-30, -30, -30}, {30, 30, 30}},                  // head
    {{-170, -90, -95}, {60, 90, 120}},                // left_shoulder
    {{}, {}},                                         // right_shoulder
    {{-5, -150, -5}, {5, 0, 5}},                      // left_elbow
    {{}, {}},                                         // right_elbow
    {{-60, -30, -60}, {60, 30, 60}},                  // left_wrist
    {{}, {}},                                         // right_wrist
    {{-20, -20, -20}, {20, 20, 20}},                  // left_hand
    {{}, {}},                                         // right_hand
};

std::array<JointLimit, kNumJoints> BuildLimits() {
  std::array<JointLimit, kNumJoints> limits;
  for (int j = 0; j < kNumJoints; ++j) {
    const bool right = JointSide(j) < 0;
    const LimitDegrees& d = kLimitDegrees[right ? MirrorJoint(j) : j];
    Eigen::Vector3d lo(d.min[0], d.min[1], d.min[2]);
    Eigen::Vector3d hi(d.max[0], d.max[1], d.max[2]);
    if (right) {  // mirror: (x, y, z) -> (x, -y, -z), so the bounds of y and z swap and negate
      lo = {d.min[0], -d.max[1], -d.max[2]};
      hi = {d.max[0], -d.min[1], -d.min[2]};
    }
    auto rad = [](double deg) { return std::abs(deg) >= kUnlimited ? deg : DegToRad(deg); };
    limits[j] = JointLimit{lo.unaryExpr(rad), hi.unaryExpr(rad)};
  }
  return limits;
}

}  // namespace

Eigen::Matrix3d RotationX(double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  return (Eigen::Matrix3d() << 1, 0, 0, 0, c, -s, 0, s, c).finished();
}
Eigen::Matrix3d RotationY(double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  return (Eigen::Matrix3d() << c, 0, s, 0, 1, 0, -s, 0, c).finished();
}
Eigen::Matrix3d RotationZ(double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  return (Eigen::Matrix3d() << c, -s, 0, s, c, 0, 0, 0, 1).finished();
}
Eigen::Matrix3d EulerToMatrix(const Eigen::Vector3d& euler) {
  return RotationY(euler.y()) * RotationX(euler.x()) * RotationZ(euler.z());
}

double BoneLength(int joint) { return motion::SmplRestSkeleton().BoneLength(joint); }

double SoleHeight(int joint) {
  switch (joint) {
    case kLeftFoot:
    case kRightFoot:
      return kFootJointSoleHeight;
    case kLeftAnkle:
    case kRightAnkle:
      return kFootJointSoleHeight - motion::SmplRestSkeleton().offsets[kLeftFoot].y();
    default:
      return 0;
  }
}

const JointLimit& JointLimits(int joint) {
  static const std::array<JointLimit, kNumJoints> limits = BuildLimits();
  return limits[joint];
}

SkeletonPose ClampToLimits(const SkeletonPose& pose) {
  SkeletonPose clamped = pose;
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& l = JointLimits(j);
    Eigen::Vector3d& e = clamped.euler[j];
    e = e.cwiseMax(l.min).cwiseMin(l.max);
  }
  return clamped;
}

bool WithinLimits(const SkeletonPose& pose, double tolerance_radians) {
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& l = JointLimits(j);
    const Eigen::Vector3d& e = pose.euler[j];
    if ((e.array() < l.min.array() - tolerance_radians).any() ||
        (e.array() > l.max.array() + tolerance_radians).any()) {
      return false;
    }
  }
  return true;
}

std::array<Eigen::Vector3d, kNumJoints> ForwardKinematics(const SkeletonPose& pose) {
  std::array<Eigen::Matrix3d, kNumJoints> local;
  for (int j = 0; j < kNumJoints; ++j) local[j] = EulerToMatrix(pose.euler[j]);
  return motion::JointPositions(pose.root_position, local, motion::SmplRestSkeleton().offsets);
}

}  // namespace bailando::corpus
