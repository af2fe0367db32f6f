// Motion cleanup (core/motion/motion_cleanup.h) and foot contacts (foot_contacts.h) on a
// synthetic walk with known contacts: RIGID's joints are exactly the forward kinematics of its
// rotations; FOOT_LOCK keeps feet still while in contact, keeps every joint above the floor and
// changes the frames outside contact little; the contacts are where the walk puts them; every
// option streams (chunks equal the whole clip).
#include "core/motion/motion_cleanup.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/common/smpl_skeleton.h"
#include "core/motion/dance_file.h"
#include "core/motion/foot_contacts.h"
#include "core/motion/kinematics.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace bailando::motion {
namespace {

using ::bailando::testing::StatusIs;

constexpr double kFps = 60.0;
constexpr int kStepFrames = 40;        // one step: the stance foot planted, the other swinging
constexpr double kStepLength = 0.40;   // metres between consecutive plants
constexpr double kSwingHeight = 0.12;  // metres the swinging ankle rises at mid-swing
constexpr double kPelvisDrop = 0.08;   // metres the pelvis sits lower than at rest (bent legs)

RestSkeleton WalkSkeleton() {
  std::array<double, kNumJoints> lengths{};
  for (int j = 1; j < kNumJoints; ++j) lengths[j] = SmplRestSkeleton().BoneLength(j);
  return MakeRestSkeleton(lengths);
}

// The knee of a two-bone leg from hip to ankle, bending forwards (+z).
Eigen::Vector3d Knee(const Eigen::Vector3d& hip, const Eigen::Vector3d& ankle, double thigh,
                     double shin) {
  Eigen::Vector3d axis = {ankle[0] - hip[0], ankle[1] - hip[1], ankle[2] - hip[2]};
  const double d = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
  for (double& v : axis) v /= d;
  // Forward (+z) made perpendicular to the axis.
  Eigen::Vector3d bend = {-axis[2] * axis[0], -axis[2] * axis[1], 1 - axis[2] * axis[2]};
  const double n = std::sqrt(bend[0] * bend[0] + bend[1] * bend[1] + bend[2] * bend[2]);
  const double along = (thigh * thigh - shin * shin + d * d) / (2 * d);
  const double off = std::sqrt(std::max(0.0, thigh * thigh - along * along));
  Eigen::Vector3d knee;
  for (int c = 0; c < 3; ++c) knee[c] = hip[c] + axis[c] * along + bend[c] / n * off;
  return knee;
}

// A walk on `skeleton` along +z, rigid bones: in step k (frames [k, k + 1) x kStepFrames) foot
// k % 2 (0 = left) stands planted at z = k x kStepLength, sliding forwards by `stance_slide`
// metres per frame (skating, as generated dances do), while the other swings from the plant
// before to the next one along an arc kSwingHeight high, eased in and out. The pelvis moves at
// constant speed, `sink` metres lower every frame (a root that drifts down). The upper body and the
// feet keep their rest orientation. (frames, 24, 3).
std::vector<float> Walk(const RestSkeleton& skeleton, int64_t frames, double stance_slide = 0,
                        double sink = 0) {
  const std::array<Eigen::Vector3d, kNumJoints> rest = skeleton.RestPositions();
  constexpr int kHips[2] = {1, 2}, kKnees[2] = {4, 5}, kAnkles[2] = {7, 8}, kToes[2] = {10, 11};
  std::vector<float> joints(frames * kPoseChannels);
  for (int64_t f = 0; f < frames; ++f) {
    const int64_t step = f / kStepFrames;
    const double s = static_cast<double>(f % kStepFrames) / kStepFrames;
    const Eigen::Vector3d pelvis = {0, -kPelvisDrop - sink * f,
                                    (static_cast<double>(f) / kStepFrames - 0.5) * kStepLength};
    std::array<Eigen::Vector3d, kNumJoints> p;
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) p[j][c] = pelvis[c] + rest[j][c];
    }
    for (int leg = 0; leg < 2; ++leg) {
      const bool stance = step % 2 == leg;
      Eigen::Vector3d ankle = rest[kAnkles[leg]];
      ankle[1] -= sink * f;
      if (stance) {
        ankle[2] = step * kStepLength + stance_slide * (f % kStepFrames);
      } else {
        // Eased: the foot leaves and lands with no horizontal speed, as a foot does.
        ankle[2] = (step - 1 + 2 * s * s * (3 - 2 * s)) * kStepLength;
        ankle[1] += kSwingHeight * std::sin(M_PI * s);
      }
      const Eigen::Vector3d& hip = p[kHips[leg]];
      const double thigh = skeleton.BoneLength(kKnees[leg]);
      const double shin = skeleton.BoneLength(kAnkles[leg]);
      p[kKnees[leg]] = Knee(hip, ankle, thigh, shin);
      p[kAnkles[leg]] = ankle;
      for (int c = 0; c < 3; ++c) {
        p[kToes[leg]][c] = ankle[c] + rest[kToes[leg]][c] - rest[kAnkles[leg]][c];
      }
    }
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c)
        joints[(f * kNumJoints + j) * 3 + c] = static_cast<float>(p[j][c]);
    }
  }
  return joints;
}

CleanedMotion Clean(const RestSkeleton& skeleton, MotionCleanup cleanup,
                    const std::vector<float>& joints, int64_t frames, int64_t chunk = 0) {
  MotionCleaner::Outputs outputs;
  outputs.rotations = true;
  outputs.foot_contacts = true;
  MotionCleaner cleaner(skeleton, cleanup, outputs, kFps);
  if (chunk == 0) chunk = frames;
  CleanedMotion all;
  all.rotations.emplace();
  for (int64_t start = 0; start < frames; start += chunk) {
    const int64_t n = std::min(chunk, frames - start);
    absl::StatusOr<CleanedMotion> part = cleaner.Convert(
        absl::MakeConstSpan(joints).subspan(start * kPoseChannels, n * kPoseChannels), n);
    EXPECT_TRUE(part.ok()) << part.status();
    if (!part.ok()) return all;
    all.num_frames += n;
    all.joints.insert(all.joints.end(), part->joints.begin(), part->joints.end());
    all.foot_contacts.insert(all.foot_contacts.end(), part->foot_contacts.begin(),
                             part->foot_contacts.end());
    all.rotations->num_frames += n;
    all.rotations->local_rotations.insert(all.rotations->local_rotations.end(),
                                          part->rotations->local_rotations.begin(),
                                          part->rotations->local_rotations.end());
    all.rotations->root_positions.insert(all.rotations->root_positions.end(),
                                         part->rotations->root_positions.begin(),
                                         part->rotations->root_positions.end());
  }
  return all;
}

double Distance(const std::vector<float>& a, const std::vector<float>& b, int64_t f, int j) {
  double d2 = 0;
  for (int c = 0; c < 3; ++c) {
    const double d = a[(f * kNumJoints + j) * 3 + c] - b[(f * kNumJoints + j) * 3 + c];
    d2 += d * d;
  }
  return std::sqrt(d2);
}

double Horizontal(const std::vector<float>& a, int64_t f, int j, int64_t g) {
  return std::hypot(a[(f * kNumJoints + j) * 3] - a[(g * kNumJoints + j) * 3],
                    a[(f * kNumJoints + j) * 3 + 2] - a[(g * kNumJoints + j) * 3 + 2]);
}

TEST(FootContactsTest, SyntheticWalkHasItsContactsWhereTheFeetStand) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  const std::vector<float> joints = Walk(skeleton, kFrames);
  FootContactDetector detector(skeleton, kFps);
  ASSERT_OK_AND_ASSIGN(const std::vector<uint8_t> contacts, detector.Detect(joints, kFrames));
  ASSERT_EQ(contacts.size(), kFrames * kNumFootContacts);
  for (int64_t f = 0; f < kFrames; ++f) {
    const int64_t step = f / kStepFrames, in_step = f % kStepFrames;
    for (int leg = 0; leg < 2; ++leg) {
      const uint8_t ankle = contacts[f * 4 + leg], toe = contacts[f * 4 + 2 + leg];
      if (step % 2 == leg && (in_step >= 1 || f == 0)) {
        // Planted (the landing frame itself still moves at the swing's speed).
        EXPECT_EQ(ankle, 1) << "frame " << f << " leg " << leg;
        EXPECT_EQ(toe, 1) << "frame " << f << " leg " << leg;
      } else if (step % 2 != leg && in_step >= kStepFrames / 4 && in_step <= 3 * kStepFrames / 4) {
        EXPECT_EQ(ankle, 0) << "frame " << f << " leg " << leg;  // mid-swing: in the air
        EXPECT_EQ(toe, 0) << "frame " << f << " leg " << leg;
      }
    }
  }
}

TEST(FootContactsTest, AStillFootSlightlyAboveTheThresholdDoesNotFlicker) {
  // A standing pose whose left foot hovers, with 1 mm of jitter, around the entry height: once in
  // contact it stays (it leaves only above kContactHeightOff).
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 200;
  std::vector<float> joints = Walk(skeleton, 1);
  joints.resize(kFrames * kPoseChannels);
  for (int64_t f = 1; f < kFrames; ++f) {
    std::copy_n(joints.begin(), kPoseChannels, joints.begin() + f * kPoseChannels);
  }
  for (int64_t f = 0; f < kFrames; ++f) {
    const float lift = static_cast<float>(kContactHeightOn - 0.002 + 0.003 * (f % 2));
    for (int j : {7, 10}) joints[(f * kNumJoints + j) * 3 + 1] += lift;
  }
  FootContactDetector detector(skeleton, kFps);
  ASSERT_OK_AND_ASSIGN(const std::vector<uint8_t> contacts, detector.Detect(joints, kFrames));
  for (int64_t f = 0; f < kFrames; ++f) EXPECT_EQ(contacts[f * 4], 1) << "frame " << f;
}

TEST(MotionCleanupTest, RigidJointsAreTheForwardKinematicsOfItsRotations) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 4 * kStepFrames;
  // Bones that stretch by up to 3% (as generated ones do): RIGID must give them fixed lengths.
  std::vector<float> joints = Walk(skeleton, kFrames, 0.002);
  for (int64_t f = 0; f < kFrames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      const float scale = 1.0f + 0.03f * std::sin(0.1f * f + j);
      joints[(f * kNumJoints + j) * 3 + 0] *= scale;
    }
  }
  for (MotionCleanup cleanup : {MotionCleanup::kRigid, MotionCleanup::kFootLock}) {
    const CleanedMotion cleaned = Clean(skeleton, cleanup, joints, kFrames);
    const std::vector<float> fk = ForwardKinematics(skeleton, *cleaned.rotations);
    const PositionError error = MeasurePositionError(fk, cleaned.joints);
    EXPECT_LT(error.max_mm, 1e-3) << MotionCleanupName(cleanup);
  }
  // NONE sends the joints as they are.
  EXPECT_EQ(Clean(skeleton, MotionCleanup::kNone, joints, kFrames).joints, joints);
}

TEST(MotionCleanupTest, ChunksEqualTheWholeClip) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 5 * kStepFrames + 3;
  const std::vector<float> joints = Walk(skeleton, kFrames, 0.002, 0.0004);
  for (MotionCleanup cleanup :
       {MotionCleanup::kNone, MotionCleanup::kRigid, MotionCleanup::kFootLock}) {
    const CleanedMotion whole = Clean(skeleton, cleanup, joints, kFrames);
    for (int64_t chunk : {1, 8, 13}) {
      const CleanedMotion chunked = Clean(skeleton, cleanup, joints, kFrames, chunk);
      EXPECT_EQ(chunked.joints, whole.joints) << MotionCleanupName(cleanup) << " chunk " << chunk;
      EXPECT_EQ(chunked.rotations->local_rotations, whole.rotations->local_rotations);
      EXPECT_EQ(chunked.rotations->root_positions, whole.rotations->root_positions);
      EXPECT_EQ(chunked.foot_contacts, whole.foot_contacts);
    }
  }
}

TEST(MotionCleanupTest, FootLockHoldsFeetStillWhileInContact) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  // The planted foot skates forwards at 0.12 m/s.
  const std::vector<float> joints = Walk(skeleton, kFrames, 0.002);
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  const int kAnkles[2] = {7, 8}, kToes[2] = {10, 11};
  int64_t checked = 0;
  // Each stance (step k, foot k % 2): the foot has been pinned since it came low before landing,
  // and it skates 0.08 m during the stance, within kMaxPinDrift.
  for (int64_t step = 1; step * kStepFrames < kFrames; ++step) {
    const int leg = static_cast<int>(step % 2);
    const int64_t first = step * kStepFrames, last = first + kStepFrames - 1;
    for (int64_t g = first; g <= last; ++g) {
      ASSERT_TRUE(locked.foot_contacts[g * 4 + leg] || locked.foot_contacts[g * 4 + 2 + leg])
          << "frame " << g;
      for (int j : {kAnkles[leg], kToes[leg]}) {
        EXPECT_LT(Horizontal(locked.joints, g, j, first), 1e-4)
            << "leg " << leg << " joint " << j << " frame " << g;
        ++checked;
      }
    }
    // The raw foot did move: the test would fail without the lock.
    EXPECT_GT(Horizontal(rigid.joints, last, kAnkles[leg], first), 0.07);
  }
  EXPECT_GT(checked, 300);
}

TEST(MotionCleanupTest, FootLockKeepsJointsAboveTheFloorAndChangesLittleOutsideContact) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  // The root sinks 0.1 mm a frame: by the end the feet are 24 mm under the floor.
  const std::vector<float> joints = Walk(skeleton, kFrames, 0.002, 0.0001);
  const double floor = -FloorHeight(skeleton);
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  double lowest_rigid = 0, lowest_locked = 0;
  double change_sum = 0, change_max = 0;
  int64_t outside = 0;
  for (int64_t f = 0; f < kFrames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      lowest_rigid = std::min(lowest_rigid, rigid.joints[(f * kNumJoints + j) * 3 + 1] - floor);
      lowest_locked = std::min(lowest_locked, locked.joints[(f * kNumJoints + j) * 3 + 1] - floor);
    }
    bool any_contact = false;
    for (int c = 0; c < kNumFootContacts; ++c) any_contact |= locked.foot_contacts[f * 4 + c] != 0;
    if (any_contact) continue;
    ++outside;
    for (int j = 0; j < kNumJoints; ++j) {
      const double d = Distance(locked.joints, rigid.joints, f, j);
      change_sum += d;
      change_max = std::max(change_max, d);
    }
  }
  EXPECT_LT(lowest_rigid, -0.02);  // the input does sink
  EXPECT_GT(lowest_locked, -1e-4);
  // The walk always has a foot down; frames outside contact are the contact detector's gaps.
  if (outside > 0) {
    EXPECT_LT(change_sum / (outside * kNumJoints), 0.02);
    EXPECT_LT(change_max, kMaxPinDrift + 0.03);
  }
  // Over the whole clip, no joint moves further than a released pin plus the sinking.
  for (int64_t f = 0; f < kFrames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      EXPECT_LT(Distance(locked.joints, rigid.joints, f, j), kMaxPinDrift + 0.03)
          << "frame " << f << " joint " << j;
    }
  }
}

TEST(MotionCleanupTest, NamesAndBadInput) {
  EXPECT_EQ(MotionCleanupFromName("foot-lock").value(), MotionCleanup::kFootLock);
  EXPECT_EQ(MotionCleanupName(MotionCleanup::kRigid), std::string("rigid"));
  EXPECT_THAT(MotionCleanupFromName("lock"), StatusIs(absl::StatusCode::kInvalidArgument));
  const RestSkeleton skeleton = WalkSkeleton();
  MotionCleaner cleaner(skeleton, MotionCleanup::kFootLock, {}, kFps);
  std::vector<float> joints = Walk(skeleton, 2);
  EXPECT_THAT(cleaner.Convert(joints, 3), StatusIs(absl::StatusCode::kInvalidArgument));
  joints[5] = std::nanf("");
  EXPECT_THAT(cleaner.Convert(joints, 2), StatusIs(absl::StatusCode::kInvalidArgument));
  // NONE with contacts only runs no IK: it checks the values itself.
  MotionCleaner::Outputs contacts_only;
  contacts_only.foot_contacts = true;
  MotionCleaner none(skeleton, MotionCleanup::kNone, contacts_only, kFps);
  EXPECT_THAT(none.Convert(joints, 2),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("frame 0")));
}

}  // namespace
}  // namespace bailando::motion
