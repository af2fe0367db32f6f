// The corpus body: bone lengths, limits and Euler forward kinematics on the SMPL skeleton.
#include "core/corpus/skeleton.h"

#include <cmath>
#include <string>

#include "core/corpus/choreography.h"
#include "core/corpus/random.h"
#include "gtest/gtest.h"

namespace bailando::corpus {
namespace {

TEST(SkeletonTest, BoneLengthsArePlausibleForAnAdult) {
  EXPECT_NEAR(BoneLength(kLeftKnee), 0.36, 0.06);   // thigh
  EXPECT_NEAR(BoneLength(kLeftAnkle), 0.39, 0.06);  // shin
  EXPECT_NEAR(BoneLength(kLeftElbow), 0.26, 0.05);  // upper arm
  EXPECT_NEAR(BoneLength(kLeftWrist), 0.25, 0.05);  // forearm
  SkeletonPose rest;
  const auto joints = ForwardKinematics(rest);
  // Standing in the rest pose, head joint about 0.6 m above the pelvis.
  EXPECT_NEAR(joints[kHead].y() - joints[kPelvis].y(), 0.6, 0.08);
  // Arm span (T-pose, hand joint to hand joint) ~1.5 m for a ~1.7 m adult.
  EXPECT_NEAR(joints[kLeftHand].x() - joints[kRightHand].x(), 1.5, 0.15);
}

TEST(SkeletonTest, ForwardKinematicsKeepsBoneLengthsUnderAnyRotation) {
  Random rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    SkeletonPose pose;
    pose.root_position = {rng.Uniform(-1, 1), rng.Uniform(0, 1), rng.Uniform(-1, 1)};
    for (Eigen::Vector3d& e : pose.euler)
      e = {rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-3, 3)};
    const auto joints = ForwardKinematics(pose);
    EXPECT_NEAR(joints[0].x(), pose.root_position.x(), 1e-12);
    for (int j = 1; j < kNumJoints; ++j) {
      EXPECT_NEAR((joints[j] - joints[kSmplParents[j]]).norm(), BoneLength(j), 1e-12);
    }
  }
}

TEST(SkeletonTest, KneeFlexionBendsTheShinBackwards) {
  SkeletonPose pose;
  pose.euler[kLeftKnee].x() = DegToRad(90);
  const auto joints = ForwardKinematics(pose);
  EXPECT_LT(joints[kLeftAnkle].z() - joints[kLeftKnee].z(),
            -0.3);  // behind the knee (the body faces +z)
  pose = SkeletonPose();
  pose.euler[kLeftShoulder].z() = DegToRad(80);  // raises the left arm
  EXPECT_GT(ForwardKinematics(pose)[kLeftWrist].y(),
            ForwardKinematics(SkeletonPose())[kLeftShoulder].y() + 0.4);
}

TEST(SkeletonTest, LimitsAreMirroredAndClampingRespectsThem) {
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& a = JointLimits(j);
    const JointLimit& b = JointLimits(MirrorJoint(j));
    EXPECT_DOUBLE_EQ(a.min.x(), b.min.x());
    EXPECT_DOUBLE_EQ(a.min.y(), -b.max.y()) << kSmplJointNames[j];
    EXPECT_DOUBLE_EQ(a.min.z(), -b.max.z()) << kSmplJointNames[j];
  }
  SkeletonPose wild;
  for (Eigen::Vector3d& e : wild.euler) e = {4, -4, 4};
  EXPECT_FALSE(WithinLimits(wild));
  const SkeletonPose clamped = ClampToLimits(wild);
  EXPECT_TRUE(WithinLimits(clamped));
  EXPECT_DOUBLE_EQ(clamped.euler[kLeftKnee].x(), DegToRad(150));
  EXPECT_DOUBLE_EQ(clamped.euler[kPelvis].y(), -4);  // the root's yaw is free
}

TEST(SkeletonTest, StandingPostureOnTheFloorHasARealisticPelvisHeight) {
  SkeletonPose pose = BasePosture(DegToRad(20), 0);
  const auto joints = PlaceOnFloor(pose);
  EXPECT_NEAR(joints[kPelvis].y(), 0.9, 0.05);
  double lowest = 1;
  for (int j : {kLeftFoot, kRightFoot}) lowest = std::min(lowest, joints[j].y());
  EXPECT_NEAR(lowest, SoleHeight(kLeftFoot), 1e-9);
}

}  // namespace
}  // namespace bailando::corpus
