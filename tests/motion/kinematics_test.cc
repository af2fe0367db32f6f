// Inverse kinematics inverts forward kinematics, reproduces positions, streams in chunks exactly,
// keeps quaternion signs continuous, and refuses bad input with the frame and bone named.
#include "core/motion/kinematics.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

#include "core/common/smpl_skeleton.h"
#include "core/motion/continuity.h"
#include "core/motion/forward_kinematics.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace bailando::motion {
namespace {

using ::bailando::testing::StatusIs;
using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using ::testing::HasSubstr;

RestSkeleton TestSkeleton() {
  std::array<double, kNumJoints> lengths{};
  for (int j = 1; j < kNumJoints; ++j) lengths[j] = SmplRestSkeleton().BoneLength(j) * 1.07;
  return MakeRestSkeleton(lengths);
}

Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g;
  Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  return q.normalized();
}

// A rotation about an axis perpendicular to `d` (a swing of a bone pointing along d).
Quaterniond RandomSwing(std::mt19937& rng, const Vector3d& d, double max_radians) {
  std::normal_distribution<double> g;
  Vector3d axis(g(rng), g(rng), g(rng));
  axis = (axis - axis.dot(d) * d).normalized();
  std::uniform_real_distribution<double> angle(-max_radians, max_radians);
  return Quaterniond(AngleAxisd(angle(rng), axis));
}

// A pose whose every rotation is visible in its joints (the set on which IK is exactly FK's
// inverse, kinematics.h): any rotation at the pelvis and spine3; at the hips and shoulders a swing
// of the limb with a twist of up to 55 degrees about it; knees and elbows bent 25..150 degrees
// about their hinge axis; swings elsewhere; identity at the leaves.
std::array<Quaterniond, kNumJoints> CanonicalPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> bend(DegToRad(25), DegToRad(150));
  std::uniform_real_distribution<double> twist(DegToRad(-55), DegToRad(55));
  std::array<Quaterniond, kNumJoints> q;
  for (int j = 0; j < kNumJoints; ++j) {
    const std::vector<int> children = SmplChildren(j);
    switch (j) {
      case kPelvis:
      case kSpine3:
        q[j] = RandomRotation(rng);
        break;
      case kLeftHip:
      case kRightHip:
      case kLeftShoulder:
      case kRightShoulder: {
        const Vector3d limb = RestDirection(children[0]);
        q[j] = RandomSwing(rng, limb, DegToRad(100)) * Quaterniond(AngleAxisd(twist(rng), limb));
        break;
      }
      case kLeftKnee:
      case kRightKnee:
        q[j] = Quaterniond(AngleAxisd(bend(rng), Vector3d::UnitX()));
        break;
      case kLeftElbow:
        q[j] = Quaterniond(AngleAxisd(bend(rng), -Vector3d::UnitY()));
        break;
      case kRightElbow:
        q[j] = Quaterniond(AngleAxisd(bend(rng), Vector3d::UnitY()));
        break;
      default:
        q[j] = children.empty() ? Quaterniond::Identity()
                                : RandomSwing(rng, RestDirection(children[0]), DegToRad(60));
    }
  }
  return q;
}

void Append(const std::array<Quaterniond, kNumJoints>& pose, const Vector3d& root,
            MotionFrames* motion) {
  for (const Quaterniond& q : pose) {
    motion->local_rotations.insert(motion->local_rotations.end(),
                                   {static_cast<float>(q.x()), static_cast<float>(q.y()),
                                    static_cast<float>(q.z()), static_cast<float>(q.w())});
  }
  motion->root_positions.insert(
      motion->root_positions.end(),
      {static_cast<float>(root.x()), static_cast<float>(root.y()), static_cast<float>(root.z())});
  ++motion->num_frames;
}

// The largest angle (degrees) between corresponding rotations, up to quaternion sign.
double MaxRotationDifference(const MotionFrames& a, const MotionFrames& b, int joint) {
  double worst = 0;
  for (int64_t f = 0; f < a.num_frames; ++f) {
    worst = std::max(worst, RotationAngleDegrees(&a.local_rotations[(f * kNumJoints + joint) * 4],
                                                 &b.local_rotations[(f * kNumJoints + joint) * 4]));
  }
  return worst;
}

// Converts every frame as a stream of its own: consecutive random poses are not a motion (their
// bones turn by up to 180 degrees between frames), and a stream's guard against pops
// (continuity.h) would rightly limit how far their rotations turn.
MotionFrames ConvertEachFrame(const RestSkeleton& skeleton, const std::vector<float>& joints,
                              int64_t frames) {
  MotionFrames all;
  for (int64_t f = 0; f < frames; ++f) {
    InverseKinematics ik(skeleton);
    absl::StatusOr<MotionFrames> one =
        ik.Convert(absl::MakeConstSpan(joints).subspan(f * kPoseChannels, kPoseChannels), 1);
    EXPECT_TRUE(one.ok()) << one.status();
    if (!one.ok()) return all;
    all.local_rotations.insert(all.local_rotations.end(), one->local_rotations.begin(),
                               one->local_rotations.end());
    all.root_positions.insert(all.root_positions.end(), one->root_positions.begin(),
                              one->root_positions.end());
    ++all.num_frames;
  }
  return all;
}

TEST(KinematicsTest, InverseKinematicsInvertsForwardKinematicsWithTwist) {
  const RestSkeleton skeleton = TestSkeleton();
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  MotionFrames motion;
  for (int f = 0; f < 200; ++f)
    Append(CanonicalPose(rng), Vector3d(g(rng), g(rng), g(rng)), &motion);
  const std::vector<float> joints = ForwardKinematics(skeleton, motion);
  const MotionFrames recovered = ConvertEachFrame(skeleton, joints, motion.num_frames);
  ASSERT_EQ(recovered.num_frames, motion.num_frames);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_LT(MaxRotationDifference(motion, recovered, j), 4e-3) << kSmplJointNames[j];
  }
  EXPECT_EQ(recovered.root_positions, motion.root_positions);
  for (size_t i = 0; i < motion.local_rotations.size(); i += 4) {
    // Up to sign, component by component.
    const float sign =
        motion.local_rotations[i] * recovered.local_rotations[i] +
                    motion.local_rotations[i + 1] * recovered.local_rotations[i + 1] +
                    motion.local_rotations[i + 2] * recovered.local_rotations[i + 2] +
                    motion.local_rotations[i + 3] * recovered.local_rotations[i + 3] <
                0
            ? -1.0f
            : 1.0f;
    for (int k = 0; k < 4; ++k) {
      ASSERT_NEAR(sign * recovered.local_rotations[i + k], motion.local_rotations[i + k], 1e-5)
          << "frame " << i / (4 * kNumJoints) << " joint " << (i / 4) % kNumJoints;
    }
  }
}

TEST(KinematicsTest, AnyPoseIsReproducedInPositions) {
  // Arbitrary rotations everywhere (twist the joints cannot show included): the rotations IK
  // finds may differ, the positions they give may not.
  const RestSkeleton skeleton = TestSkeleton();
  std::mt19937 rng(11);
  MotionFrames motion;
  for (int f = 0; f < 100; ++f) {
    std::array<Quaterniond, kNumJoints> pose;
    for (Quaterniond& q : pose) q = RandomRotation(rng);
    Append(pose, Vector3d(0.1 * f, 0.9, -0.05 * f), &motion);
  }
  const std::vector<float> joints = ForwardKinematics(skeleton, motion);
  const MotionFrames recovered = ConvertEachFrame(skeleton, joints, motion.num_frames);
  const PositionError error = MeasurePositionError(ForwardKinematics(skeleton, recovered), joints);
  EXPECT_LT(error.max_mm, 0.01);
}

// A dancer-like motion: every joint moving smoothly (about one cycle a second at 60 fps), the
// pelvis and spine3 turning freely, limbs swinging and twisting, knees and elbows bending from
// slightly hyperextended (-10 degrees) to 130 degrees and back.
MotionFrames SmoothMotion(int frames, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> phase(0, 2 * kPi), rate(0.6, 1.4);
  struct Wave {
    Vector3d axis;
    double phase, rate;
  };
  std::array<std::array<Wave, 2>, kNumJoints> waves;
  for (auto& joint : waves) {
    for (Wave& w : joint)
      w = {Vector3d(g(rng), g(rng), g(rng)).normalized(), phase(rng), rate(rng)};
  }
  MotionFrames motion;
  for (int f = 0; f < frames; ++f) {
    const double t = 2 * kPi * f / 60.0;
    auto wave = [&](int j, int k, double amplitude) {
      return amplitude * std::sin(waves[j][k].rate * t + waves[j][k].phase);
    };
    std::array<Quaterniond, kNumJoints> pose;
    for (int j = 0; j < kNumJoints; ++j) {
      const std::vector<int> children = SmplChildren(j);
      if (children.empty()) {
        pose[j] = Quaterniond::Identity();
      } else if (j == kPelvis || j == kSpine3) {
        pose[j] = AngleAxisd(wave(j, 0, 1.5), waves[j][0].axis) *
                  AngleAxisd(wave(j, 1, 1.0), waves[j][1].axis);
      } else if (j == kLeftKnee || j == kRightKnee || j == kLeftElbow || j == kRightElbow) {
        const Vector3d hinge = j == kLeftKnee || j == kRightKnee ? Vector3d(Vector3d::UnitX())
                               : j == kLeftElbow                 ? Vector3d(-Vector3d::UnitY())
                                                                 : Vector3d(Vector3d::UnitY());
        pose[j] = AngleAxisd(DegToRad(60) + wave(j, 0, DegToRad(70)), hinge);
      } else {
        const Vector3d limb = RestDirection(children[0]);
        const Vector3d across = (waves[j][0].axis - waves[j][0].axis.dot(limb) * limb).normalized();
        pose[j] = AngleAxisd(wave(j, 0, DegToRad(60)), across) *
                  AngleAxisd(wave(j, 1, DegToRad(40)), limb);
      }
    }
    Append(pose, Vector3d(0.01 * f, 0, 0), &motion);
  }
  return motion;
}

TEST(KinematicsTest, ChunkedConversionEqualsTheWholeClip) {
  const RestSkeleton skeleton = TestSkeleton();
  const MotionFrames motion = SmoothMotion(300, 3);
  const std::vector<float> joints = ForwardKinematics(skeleton, motion);
  InverseKinematics whole(skeleton);
  ASSERT_OK_AND_ASSIGN(const MotionFrames expected, whole.Convert(joints, motion.num_frames));
  InverseKinematics chunked(skeleton);
  MotionFrames got;
  int64_t done = 0;
  for (int k = 0; done < motion.num_frames; ++k) {
    const int64_t sizes[] = {1, 8, 7, 64, 13};
    const int64_t n = std::min<int64_t>(sizes[k % 5], motion.num_frames - done);
    ASSERT_OK_AND_ASSIGN(
        const MotionFrames part,
        chunked.Convert(
            absl::MakeConstSpan(joints).subspan(done * kPoseChannels, n * kPoseChannels), n));
    got.local_rotations.insert(got.local_rotations.end(), part.local_rotations.begin(),
                               part.local_rotations.end());
    got.root_positions.insert(got.root_positions.end(), part.root_positions.begin(),
                              part.root_positions.end());
    done += n;
  }
  ASSERT_EQ(done, motion.num_frames);
  EXPECT_EQ(got.local_rotations, expected.local_rotations) << "bit for bit";
  EXPECT_EQ(got.root_positions, expected.root_positions);
  EXPECT_EQ(chunked.frames_converted(), motion.num_frames);
}

TEST(KinematicsTest, QuaternionSignsAreContinuousAndThereAreNoPops) {
  const RestSkeleton skeleton = TestSkeleton();
  const MotionFrames motion = SmoothMotion(400, 9);
  InverseKinematics ik(skeleton);
  ASSERT_OK_AND_ASSIGN(const MotionFrames recovered,
                       ik.Convert(ForwardKinematics(skeleton, motion), motion.num_frames));
  for (int64_t f = 1; f < recovered.num_frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      double dot = 0;
      for (int k = 0; k < 4; ++k) {
        dot += recovered.local_rotations[((f - 1) * kNumJoints + j) * 4 + k] *
               recovered.local_rotations[(f * kNumJoints + j) * 4 + k];
      }
      ASSERT_GE(dot, 0) << "sign flip at frame " << f << " joint " << kSmplJointNames[j];
    }
  }
  const RotationJumps jumps = MeasureRotationJumps(recovered);
  EXPECT_EQ(jumps.pops, 0) << "largest jump " << jumps.max_degrees << " degrees";
  // No faster than the motion itself, give or take the frames where a limb straightens.
  EXPECT_LT(jumps.max_degrees, MeasureRotationJumps(motion).max_degrees + 10.0);
  EXPECT_GE(recovered.local_rotations[3], 0) << "the first frame has w >= 0";
}

TEST(KinematicsTest, StraighteningALimbDoesNotFlipItsTwist) {
  // A knee bending from +40 degrees through straight to -20 (hyperextension) and back: the limb
  // plane's normal turns over twice, the hip's twist must stay smooth.
  const RestSkeleton skeleton = TestSkeleton();
  MotionFrames motion;
  std::array<Quaterniond, kNumJoints> pose;
  for (Quaterniond& q : pose) q = Quaterniond::Identity();
  for (int f = 0; f <= 240; ++f) {
    const double knee = DegToRad(f <= 120 ? 40.0 - f * 0.5 : -20.0 + (f - 120) * 0.5);
    pose[kLeftKnee] = Quaterniond(AngleAxisd(knee, Vector3d::UnitX()));
    pose[kLeftHip] = Quaterniond(AngleAxisd(0.3, Vector3d::UnitZ()));
    Append(pose, Vector3d::Zero(), &motion);
  }
  InverseKinematics ik(skeleton);
  ASSERT_OK_AND_ASSIGN(const MotionFrames recovered,
                       ik.Convert(ForwardKinematics(skeleton, motion), motion.num_frames));
  const RotationJumps jumps = MeasureRotationJumps(recovered, 5.0);
  EXPECT_EQ(jumps.pops, 0) << "largest jump " << jumps.max_degrees << " degrees per frame";
}

TEST(KinematicsTest, RotationAngleIsTheAngleOfTheRotation) {
  // 90 degrees about z, and 170 degrees about x against its negated quaternion (the same
  // rotation up to sign, so 170 either way).
  const float identity[4] = {0, 0, 0, 1};
  const float quarter[4] = {0, 0, static_cast<float>(std::sqrt(0.5)),
                            static_cast<float>(std::sqrt(0.5))};
  EXPECT_NEAR(RotationAngleDegrees(identity, quarter), 90.0, 1e-4);
  const double h = DegToRad(85.0);
  const float turn[4] = {-static_cast<float>(std::sin(h)), 0, 0, -static_cast<float>(std::cos(h))};
  EXPECT_NEAR(RotationAngleDegrees(identity, turn), 170.0, 1e-4);
}

int64_t FramesBeyondAllowance(const MotionFrames& motion, const std::vector<float>& joints,
                              std::string* worst) {
  int64_t frames = 0;
  double excess = 0;
  for (int j = 0; j < kNumJoints; ++j) {
    const JointContinuity c = MeasureContinuity(motion, joints)[j];
    frames += c.frames_beyond_allowance;
    if (c.max_excess_degrees > excess) {
      excess = c.max_excess_degrees;
      *worst = std::string(kSmplJointNames[j]) + " turns " + std::to_string(c.max_turn_degrees) +
               " degrees at frame " + std::to_string(c.max_turn_frame);
    }
  }
  return frames;
}

TEST(KinematicsTest, HipsSlidingTogetherAndCrossingDoNotSpinThePelvis) {
  // Generated hips slide towards the middle and even cross (the demo model's sampled dances do):
  // the pelvis's three children become nearly collinear and its best fit flips by 180 degrees
  // although no bone turns by more than a few degrees a frame. The pelvis must stay continuous.
  const RestSkeleton skeleton = TestSkeleton();
  MotionFrames rest;
  std::array<Quaterniond, kNumJoints> pose;
  for (Quaterniond& q : pose) q = Quaterniond::Identity();
  Append(pose, Vector3d(0, 0.9, 0), &rest);
  const std::vector<float> standing = ForwardKinematics(skeleton, rest);
  std::vector<float> joints;
  constexpr int kFrames = 120;
  for (int f = 0; f < kFrames; ++f) {
    std::vector<float> frame = standing;
    // Each leg moves sideways as a whole: the hip from its rest x to 40% of it on the other side.
    const float shift = static_cast<float>(1.4 * f / (kFrames - 1));
    for (int j : {kLeftHip, kLeftKnee, kLeftAnkle, kLeftFoot, kRightHip, kRightKnee, kRightAnkle,
                  kRightFoot}) {
      const int hip = JointSide(j) > 0 ? kLeftHip : kRightHip;
      frame[3 * j] -= shift * (standing[3 * hip] - standing[0]);
    }
    joints.insert(joints.end(), frame.begin(), frame.end());
  }
  InverseKinematics ik(skeleton);
  ASSERT_OK_AND_ASSIGN(const MotionFrames motion, ik.Convert(joints, kFrames));
  std::string worst;
  EXPECT_EQ(FramesBeyondAllowance(motion, joints, &worst), 0) << worst;
  EXPECT_LT(MeasureRotationJumps(motion).max_degrees, kPopDegrees);
}

TEST(KinematicsTest, NearlyStraightArmTwistingDoesNotPop) {
  // An arm bent 2-40 degrees, hyperextended at times, whose bend plane turns about the upper arm
  // by 6 degrees a frame: while nearly straight its twist is unseen, and when it bends again the
  // plane it shows may be half a turn from the twist the arm kept. No rotation may pop.
  const RestSkeleton skeleton = TestSkeleton();
  MotionFrames motion;
  std::array<Quaterniond, kNumJoints> pose;
  for (Quaterniond& q : pose) q = Quaterniond::Identity();
  for (int f = 0; f < 360; ++f) {
    const double bend = DegToRad(2.0 + 38.0 * std::pow(std::sin(kPi * f / 90.0), 2));
    const double sign = (f / 90) % 2 == 0 ? 1.0 : -1.0;  // every other bend backwards
    pose[kLeftElbow] = Quaterniond(AngleAxisd(sign * bend, -Vector3d::UnitY()));
    pose[kLeftShoulder] = Quaterniond(AngleAxisd(0.4, Vector3d::UnitZ())) *
                          Quaterniond(AngleAxisd(DegToRad(6.0 * f), Vector3d::UnitX()));
    Append(pose, Vector3d::Zero(), &motion);
  }
  const std::vector<float> joints = ForwardKinematics(skeleton, motion);
  InverseKinematics ik(skeleton);
  ASSERT_OK_AND_ASSIGN(const MotionFrames recovered, ik.Convert(joints, motion.num_frames));
  std::string worst;
  EXPECT_EQ(FramesBeyondAllowance(recovered, joints, &worst), 0) << worst;
}

TEST(KinematicsTest, EstimatedSkeletonHasTheBoneLengthsOfTheClip) {
  const RestSkeleton skeleton = TestSkeleton();
  const MotionFrames motion = SmoothMotion(50, 4);
  ASSERT_OK_AND_ASSIGN(const RestSkeleton estimated,
                       EstimateRestSkeleton(ForwardKinematics(skeleton, motion), 50));
  for (int j = 1; j < kNumJoints; ++j) {
    EXPECT_NEAR(estimated.BoneLength(j), skeleton.BoneLength(j), 1e-6) << kSmplJointNames[j];
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(estimated.offsets[j][c], skeleton.offsets[j][c], 1e-6);
  }
}

// The one forward kinematics takes any rotation type: quaternions and their matrices place the
// joints alike, and bones keep their rest lengths (BoneLength of the frame).
TEST(KinematicsTest, JointPositionsAgreeForQuaternionsAndMatrices) {
  std::mt19937 rng(5);
  std::array<Quaterniond, kNumJoints> quaternions;
  std::array<Eigen::Matrix3d, kNumJoints> matrices;
  for (int j = 0; j < kNumJoints; ++j) {
    quaternions[j] = RandomRotation(rng);
    matrices[j] = quaternions[j].toRotationMatrix();
  }
  const RestSkeleton& skeleton = SmplRestSkeleton();
  const Vector3d root(0.1, 0.9, -0.2);
  const std::array<Vector3d, kNumJoints> a = JointPositions(root, quaternions, skeleton.offsets);
  const std::array<Vector3d, kNumJoints> b = JointPositions(root, matrices, skeleton.offsets);
  std::vector<float> frame(kPoseChannels);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_LT((a[j] - b[j]).norm(), 1e-12) << kSmplJointNames[j];
    for (int c = 0; c < 3; ++c) frame[3 * j + c] = static_cast<float>(a[j][c]);
  }
  EXPECT_EQ(a[0], root);
  for (int j = 1; j < kNumJoints; ++j) {
    EXPECT_NEAR(BoneLength(frame.data(), j), skeleton.BoneLength(j), 1e-6) << kSmplJointNames[j];
    const std::array<double, 3> o = SmplRestOffset(j);
    EXPECT_DOUBLE_EQ(skeleton.BoneLength(j), std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]));
  }
  frame[3 * kLeftKnee + 1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(std::isfinite(BoneLength(frame.data(), kLeftKnee)));
}

TEST(KinematicsTest, BadInputIsRefusedNamingTheFrameAndBone) {
  const RestSkeleton skeleton = TestSkeleton();
  const MotionFrames motion = SmoothMotion(3, 2);
  std::vector<float> joints = ForwardKinematics(skeleton, motion);
  InverseKinematics ik(skeleton);
  EXPECT_THAT(ik.Convert(joints, 2),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected 2 x 24 x 3")));
  std::vector<float> nan = joints;
  nan[kPoseChannels + 3 * kLeftWrist + 1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT(ik.Convert(nan, 3), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr("frame 1, joint left_wrist is not finite")));
  std::vector<float> collapsed = joints;
  for (int c = 0; c < 3; ++c) {
    collapsed[2 * kPoseChannels + 3 * kLeftKnee + c] =
        collapsed[2 * kPoseChannels + 3 * kLeftHip + c];
  }
  EXPECT_THAT(ik.Convert(collapsed, 3),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame 2, the bone left_hip -> left_knee has zero length")));
  EXPECT_EQ(ik.frames_converted(), 0) << "failed calls leave the stream where it was";
  EXPECT_THAT(EstimateRestSkeleton(collapsed, 0), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(EstimateRestSkeleton(nan, 3), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace bailando::motion
