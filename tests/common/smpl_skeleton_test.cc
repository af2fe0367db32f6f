// The shared SMPL skeleton: SMPL's order and tree, the body split, mirror symmetry of the rest
// pose.
#include "core/common/smpl_skeleton.h"

#include <cmath>
#include <set>
#include <string>

#include "gtest/gtest.h"

namespace bailando {
namespace {

TEST(SmplSkeletonTest, JointOrderAndParentsAreSmpl) {
  EXPECT_STREQ(kSmplJointNames[0], "pelvis");
  EXPECT_STREQ(kSmplJointNames[12], "neck");
  EXPECT_STREQ(kSmplJointNames[15], "head");
  EXPECT_STREQ(kSmplJointNames[23], "right_hand");
  const std::array<int, kNumJoints> smpl = {-1, 0, 0, 0,  1,  2,  3,  4,  5,  6,  7,  8,
                                            9,  9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};
  EXPECT_EQ(kSmplParents, smpl);
  EXPECT_EQ(SmplBones().size(), 23u);
  for (int j = 1; j < kNumJoints; ++j) EXPECT_LT(kSmplParents[j], j);
  EXPECT_EQ(SmplChildren(kSpine3), (std::vector<int>{kNeck, kLeftCollar, kRightCollar}));
  EXPECT_TRUE(SmplChildren(kHead).empty());
}

TEST(SmplSkeletonTest, TheBodyHalvesPartitionTheJoints) {
  std::set<int> all(kUpperBodyJoints.begin(), kUpperBodyJoints.end());
  all.insert(kLowerBodyJoints.begin(), kLowerBodyJoints.end());
  EXPECT_EQ(all.size(), static_cast<size_t>(kNumJoints));
  EXPECT_EQ(kLowerBodyJoints[0], kPelvis) << "the lower half carries the root";
}

TEST(SmplSkeletonTest, SidesMirrorEachOther) {
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string name = kSmplJointNames[j];
    const int m = MirrorJoint(j);
    EXPECT_EQ(MirrorJoint(m), j);
    EXPECT_EQ(JointSide(m), -JointSide(j)) << name;
    const auto a = SmplRestOffset(j), b = SmplRestOffset(m);
    EXPECT_DOUBLE_EQ(a[0], -b[0]) << name;
    EXPECT_DOUBLE_EQ(a[1], b[1]) << name;
    EXPECT_DOUBLE_EQ(a[2], b[2]) << name;
  }
}

TEST(SmplSkeletonTest, TheRestPoseIsATPoseWithYUp) {
  // Legs point down, the spine up, arms out along +-x.
  EXPECT_LT(SmplRestOffset(kLeftKnee)[1], -0.3);
  EXPECT_GT(SmplRestOffset(kSpine1)[1], 0.05);
  EXPECT_GT(SmplRestOffset(kLeftElbow)[0], 0.2);
  EXPECT_LT(SmplRestOffset(kRightWrist)[0], -0.2);
  EXPECT_EQ(SmplRestOffset(kPelvis), (std::array<double, 3>{0, 0, 0}));
}

}  // namespace
}  // namespace bailando
