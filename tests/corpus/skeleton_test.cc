// SMPL skeleton tables and forward kinematics.
#include "core/corpus/skeleton.h"

#include <cmath>
#include <string>

#include "core/corpus/choreography.h"
#include "core/corpus/random.h"
#include "gtest/gtest.h"

namespace bailando::corpus {
namespace {

TEST(SkeletonTest, JointOrderAndParentsAreSmpl) {
  EXPECT_STREQ(JointNames()[0], "pelvis");
  EXPECT_STREQ(JointNames()[12], "neck");
  EXPECT_STREQ(JointNames()[15], "head");
  EXPECT_STREQ(JointNames()[23], "right_hand");
  const std::array<int, kNumJoints> smpl = {-1, 0, 0, 0,  1,  2,  3,  4,  5,  6,  7,  8,
                                            9,  9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};
  EXPECT_EQ(JointParents(), smpl);
  EXPECT_EQ(Bones().size(), 23u);
  for (int j = 1; j < kNumJoints; ++j) EXPECT_LT(JointParents()[j], j);
}

TEST(SkeletonTest, SidesMirrorEachOther) {
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string name = JointNames()[j];
    const int m = MirrorJoint(j);
    EXPECT_EQ(MirrorJoint(m), j);
    EXPECT_EQ(JointSide(m), -JointSide(j)) << name;
    const Vec3 a = RestOffset(j), b = RestOffset(m);
    EXPECT_DOUBLE_EQ(a.x, -b.x) << name;
    EXPECT_DOUBLE_EQ(a.y, b.y) << name;
    EXPECT_DOUBLE_EQ(a.z, b.z) << name;
  }
}

TEST(SkeletonTest, BoneLengthsArePlausibleForAnAdult) {
  EXPECT_NEAR(BoneLength(kLeftKnee), 0.36, 0.06);   // thigh
  EXPECT_NEAR(BoneLength(kLeftAnkle), 0.39, 0.06);  // shin
  EXPECT_NEAR(BoneLength(kLeftElbow), 0.26, 0.05);  // upper arm
  EXPECT_NEAR(BoneLength(kLeftWrist), 0.25, 0.05);  // forearm
  SkeletonPose rest;
  const auto joints = ForwardKinematics(rest);
  // Standing in the rest pose, head joint about 0.6 m above the pelvis.
  EXPECT_NEAR(joints[kHead].y - joints[kPelvis].y, 0.6, 0.08);
  // Arm span (T-pose, hand joint to hand joint) ~1.5 m for a ~1.7 m adult.
  EXPECT_NEAR(joints[kLeftHand].x - joints[kRightHand].x, 1.5, 0.15);
}

TEST(SkeletonTest, ForwardKinematicsKeepsBoneLengthsUnderAnyRotation) {
  Random rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    SkeletonPose pose;
    pose.root_position = {rng.Uniform(-1, 1), rng.Uniform(0, 1), rng.Uniform(-1, 1)};
    for (Vec3& e : pose.euler) e = {rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-3, 3)};
    const auto joints = ForwardKinematics(pose);
    EXPECT_NEAR(joints[0].x, pose.root_position.x, 1e-12);
    for (int j = 1; j < kNumJoints; ++j) {
      EXPECT_NEAR((joints[j] - joints[JointParents()[j]]).Norm(), BoneLength(j), 1e-12);
    }
  }
}

TEST(SkeletonTest, KneeFlexionBendsTheShinBackwards) {
  SkeletonPose pose;
  pose.euler[kLeftKnee].x = DegToRad(90);
  const auto joints = ForwardKinematics(pose);
  EXPECT_LT(joints[kLeftAnkle].z - joints[kLeftKnee].z,
            -0.3);  // behind the knee (the body faces +z)
  pose = SkeletonPose();
  pose.euler[kLeftShoulder].z = DegToRad(80);  // raises the left arm
  EXPECT_GT(ForwardKinematics(pose)[kLeftWrist].y,
            ForwardKinematics(SkeletonPose())[kLeftShoulder].y + 0.4);
}

TEST(SkeletonTest, LimitsAreMirroredAndClampingRespectsThem) {
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& a = JointLimits(j);
    const JointLimit& b = JointLimits(MirrorJoint(j));
    EXPECT_DOUBLE_EQ(a.min.x, b.min.x);
    EXPECT_DOUBLE_EQ(a.min.y, -b.max.y) << JointNames()[j];
    EXPECT_DOUBLE_EQ(a.min.z, -b.max.z) << JointNames()[j];
  }
  SkeletonPose wild;
  for (Vec3& e : wild.euler) e = {4, -4, 4};
  EXPECT_FALSE(WithinLimits(wild));
  const SkeletonPose clamped = ClampToLimits(wild);
  EXPECT_TRUE(WithinLimits(clamped));
  EXPECT_DOUBLE_EQ(clamped.euler[kLeftKnee].x, DegToRad(150));
  EXPECT_DOUBLE_EQ(clamped.euler[kPelvis].y, -4);  // the root's yaw is free
}

TEST(SkeletonTest, StandingPostureOnTheFloorHasARealisticPelvisHeight) {
  SkeletonPose pose = BasePosture(DegToRad(20), 0);
  const auto joints = PlaceOnFloor(pose);
  EXPECT_NEAR(joints[kPelvis].y, 0.9, 0.05);
  double lowest = 1;
  for (int j : {kLeftFoot, kRightFoot}) lowest = std::min(lowest, joints[j].y);
  EXPECT_NEAR(lowest, SoleHeight(kLeftFoot), 1e-9);
}

}  // namespace
}  // namespace bailando::corpus
