// Motion cleanup (core/motion/motion_cleanup.h) and foot contacts (foot_contacts.h) on a
// synthetic walk with known contacts: RIGID's joints are exactly the forward kinematics of its
// rotations; FOOT_LOCK keeps feet still while in contact, keeps every joint above the floor and
// changes the frames outside contact little; the contacts are where the walk puts them; every
// option streams (chunks equal the whole clip).
#include "core/motion/motion_cleanup.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>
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
// swinging foot keep their rest orientation; the planted foot turns its heading (about its ankle)
// by `stance_turn` radians a frame (a foot that twists on the floor). (frames, 24, 3).
std::vector<float> Walk(const RestSkeleton& skeleton, int64_t frames, double stance_slide = 0,
                        double sink = 0, double stance_turn = 0) {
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
      const double turn = stance ? stance_turn * static_cast<double>(f % kStepFrames) : 0;
      const double fx = rest[kToes[leg]][0] - rest[kAnkles[leg]][0];
      const double fz = rest[kToes[leg]][2] - rest[kAnkles[leg]][2];
      p[kToes[leg]][0] = ankle[0] + std::cos(turn) * fx + std::sin(turn) * fz;
      p[kToes[leg]][1] = ankle[1] + rest[kToes[leg]][1] - rest[kAnkles[leg]][1];
      p[kToes[leg]][2] = ankle[2] - std::sin(turn) * fx + std::cos(turn) * fz;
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
    all.foot_lock.pinned += part->foot_lock.pinned;
    all.foot_lock.stepped += part->foot_lock.stepped;
    all.foot_lock.pivoting += part->foot_lock.pivoting;
    all.foot_lock.kept_apart += part->foot_lock.kept_apart;
    all.foot_lock.lifted_frames += part->foot_lock.lifted_frames;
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

// A standing pose (the walk's first frame) held for `frames` frames, the whole body raised by
// height(f) metres in frame f. (frames, 24, 3).
template <typename Height>
std::vector<float> StandingRaisedBy(const RestSkeleton& skeleton, int64_t frames, Height height) {
  const std::vector<float> pose = Walk(skeleton, 1);
  std::vector<float> joints(frames * kPoseChannels);
  for (int64_t f = 0; f < frames; ++f) {
    for (int v = 0; v < kPoseChannels; ++v) {
      joints[f * kPoseChannels + v] = pose[v] + (v % 3 == 1 ? static_cast<float>(height(f)) : 0);
    }
  }
  return joints;
}

TEST(FootContactsTest, FeetStandingHigherAfterTheBodyRoseAreInContactWithinASecond) {
  // The body stands, rises 0.10 m in 10 frames (a generated root that bounced up out of a sink)
  // and stands there: within a second the feet are on the ground again. (With a 2 s window the
  // feet of a held-out dance that did this slid on, out of contact, for 2 s.)
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kRise = 60, kRiseFrames = 10, kFrames = 260;
  const std::vector<float> joints = StandingRaisedBy(skeleton, kFrames, [](int64_t f) {
    return 0.10 * std::clamp(static_cast<double>(f - kRise) / kRiseFrames, 0.0, 1.0);
  });
  FootContactDetector detector(skeleton, kFps);
  ASSERT_OK_AND_ASSIGN(const std::vector<uint8_t> contacts, detector.Detect(joints, kFrames));
  for (int64_t f = 0; f < kFrames; ++f) {
    const bool before_rise = f < kRise;
    const bool ground_caught_up = f >= kRise + kRiseFrames + static_cast<int64_t>(kFps);
    if (!before_rise && !ground_caught_up) continue;
    for (int c = 0; c < kNumFootContacts; ++c) {
      EXPECT_EQ(contacts[f * kNumFootContacts + c], 1) << "frame " << f << " point " << c;
    }
  }
}

TEST(FootContactsTest, FeetInTheAirOfAJumpAreNotInContact) {
  // A 0.6 s jump, 0.30 m high at its top: the ground's window still holds the take-off, so the
  // feet are in the air while they are above the contact height.
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kTakeOff = 60, kAirFrames = 36, kFrames = 140;
  const auto height = [](int64_t f) {
    const double s = static_cast<double>(f - kTakeOff) / kAirFrames;
    return s > 0 && s < 1 ? 4 * 0.30 * s * (1 - s) : 0.0;
  };
  const std::vector<float> joints = StandingRaisedBy(skeleton, kFrames, height);
  FootContactDetector detector(skeleton, kFps);
  ASSERT_OK_AND_ASSIGN(const std::vector<uint8_t> contacts, detector.Detect(joints, kFrames));
  int64_t airborne = 0;
  for (int64_t f = 0; f < kFrames; ++f) {
    if (height(f) <= kContactHeightOff) continue;
    ++airborne;
    for (int c = 0; c < kNumFootContacts; ++c) {
      EXPECT_EQ(contacts[f * kNumFootContacts + c], 0) << "frame " << f << " point " << c;
    }
  }
  EXPECT_GT(airborne, kAirFrames / 2);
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

// Every option converts `joints` ((frames, 24, 3)) in chunks of 1, 8 and 13 frames exactly as
// in one call.
void ExpectChunksEqualTheWholeClip(const RestSkeleton& skeleton, const std::vector<float>& joints,
                                   int64_t frames) {
  for (MotionCleanup cleanup :
       {MotionCleanup::kNone, MotionCleanup::kRigid, MotionCleanup::kFootLock}) {
    const CleanedMotion whole = Clean(skeleton, cleanup, joints, frames);
    for (int64_t chunk : {1, 8, 13}) {
      const CleanedMotion chunked = Clean(skeleton, cleanup, joints, frames, chunk);
      EXPECT_EQ(chunked.joints, whole.joints) << MotionCleanupName(cleanup) << " chunk " << chunk;
      EXPECT_EQ(chunked.rotations->local_rotations, whole.rotations->local_rotations);
      EXPECT_EQ(chunked.rotations->root_positions, whole.rotations->root_positions);
      EXPECT_EQ(chunked.foot_contacts, whole.foot_contacts);
    }
  }
}

TEST(MotionCleanupTest, ChunksEqualTheWholeClip) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 5 * kStepFrames + 3;
  // A sinking walk (the root's lift), and one whose planted feet slide far and spin at 3 rad/s
  // (the steps, the pivots and their heels, the catch-ups).
  const std::vector<float> sinking = Walk(skeleton, kFrames, 0.002, 0.0004);
  const std::vector<float> spinning = Walk(skeleton, kFrames, 0.006, 0, 0.05);
  for (const std::vector<float>* joints : {&sinking, &spinning}) {
    ExpectChunksEqualTheWholeClip(skeleton, *joints, kFrames);
  }
  const CleanedMotion spun = Clean(skeleton, MotionCleanup::kFootLock, spinning, kFrames);
  EXPECT_GT(spun.foot_lock.stepped, 0);
  EXPECT_GT(spun.foot_lock.pivoting, 0);
}

TEST(MotionCleanupTest, FootLockHoldsFeetStillWhileInContact) {
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  // The planted foot skates forwards at 0.09 m/s.
  const std::vector<float> joints = Walk(skeleton, kFrames, 0.0015);
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  const int kAnkles[2] = {7, 8}, kToes[2] = {10, 11};
  int64_t checked = 0;
  // Each stance (step k, foot k % 2): the foot has been pinned since it came low before landing,
  // and it skates 0.06 m during the stance, within kPinSlack.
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
    EXPECT_GT(Horizontal(rigid.joints, last, kAnkles[leg], first), 0.05);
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

// The largest horizontal step any of `joints` makes between consecutive frames in which leg
// `leg`'s foot is in contact (both frames), metres.
double LargestStepInContact(const CleanedMotion& motion, int leg,
                            std::initializer_list<int> joints) {
  double largest = 0;
  for (int64_t f = 1; f < motion.num_frames; ++f) {
    auto contact = [&](int64_t g) {
      return motion.foot_contacts[g * 4 + leg] || motion.foot_contacts[g * 4 + 2 + leg];
    };
    if (!contact(f) || !contact(f - 1)) continue;
    for (int j : joints) largest = std::max(largest, Horizontal(motion.joints, f, j, f - 1));
  }
  return largest;
}

TEST(MotionCleanupTest, FootLockHoldsATwistingFootStill) {
  // The planted foot turns by 0.2 degrees a frame (8 degrees a stance) about its ankle: its toe
  // sweeps ~18 mm over the floor. The pin holds the foot's heading (within kHeadingSlack, then
  // creeping, turning on the toe): the toe stays within a few millimetres over the stance, and
  // no contact frame moves the foot faster than the pin's creep. Before, the foot kept the
  // generated heading and its toe swept on (17 mm a stance).
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  const double turn = 0.2 * M_PI / 180;
  const std::vector<float> joints = Walk(skeleton, kFrames, 0, 0, turn);
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  for (int leg = 0; leg < 2; ++leg) {
    EXPECT_LT(LargestStepInContact(locked, leg, {7 + leg, 10 + leg}), kPinCreepSpeed / kFps + 1e-4)
        << "leg " << leg;
  }
  for (int64_t step = 1; step < 6; ++step) {
    const int toe = 10 + static_cast<int>(step % 2);
    const int64_t first = step * kStepFrames, last = first + kStepFrames - 1;
    EXPECT_GT(Horizontal(rigid.joints, last, toe, first), 0.015) << "step " << step;
    EXPECT_LT(Horizontal(locked.joints, last, toe, first), 0.005) << "step " << step;
  }
}

TEST(MotionCleanupTest, FootLockTurnsAReleasedFootRoundSmoothly) {
  // The planted foot turns 2 degrees a frame (80 degrees a stance); the pin holds its heading
  // behind (creeping, at most kMaxHeadingDrift), and at lift-off the generated foot is back at
  // its rest heading: the shown foot has a heading gap of tens of degrees to close. It turns no
  // faster than kMaxCatchUpTurnSpeed (and the pin's creep), never snaps round. Before, the gap
  // closed with the catch-up's distance and the foot turned up to 15 degrees in a frame.
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  const std::vector<float> joints = Walk(skeleton, kFrames, 0, 0, 2.0 * M_PI / 180);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  auto heading = [&](int64_t f, int leg) {
    const float* p = &locked.joints[f * kPoseChannels];
    const int ankle = kLeftAnkle + leg, toe = kLeftFoot + leg;
    return std::atan2(p[toe * 3] - p[ankle * 3], p[toe * 3 + 2] - p[ankle * 3 + 2]);
  };
  double fastest = 0;
  for (int64_t f = 1; f < kFrames; ++f) {
    for (int leg = 0; leg < 2; ++leg) {
      fastest = std::max(fastest,
                         std::abs(std::remainder(heading(f, leg) - heading(f - 1, leg), 2 * M_PI)));
    }
  }
  EXPECT_LT(fastest, (kMaxCatchUpTurnSpeed + kHeadingCreepSpeed) / kFps + 1e-3) << fastest;
  EXPECT_GT(fastest, 0.5 * kMaxCatchUpTurnSpeed / kFps);  // the heading does catch up
}

TEST(MotionCleanupTest, FootLockFollowsALongSlideWithoutSnapping) {
  // The planted foot skates 0.24 m a stance (0.36 m/s), beyond kMaxPinDrift: the pin holds, then
  // creeps after it, and once the generated foot is kMaxPinDrift ahead the foot steps after it,
  // lifted: every contact frame that moves the foot by more than 20 mm (three times the generated
  // foot's own step) has it at least 10 mm off the ground it stood on. Before, the pin was let go
  // at 0.15 m and the foot snapped forwards on the floor (79 mm in one frame).
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  const double slide = 0.006;
  const std::vector<float> joints = Walk(skeleton, kFrames, slide);
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  int64_t fast = 0;
  for (int64_t f = 1; f < kFrames; ++f) {
    for (int leg = 0; leg < 2; ++leg) {
      auto contact = [&](int64_t g) {
        return locked.foot_contacts[g * 4 + leg] || locked.foot_contacts[g * 4 + 2 + leg];
      };
      const int ankle = 7 + leg;
      if (!contact(f) || !contact(f - 1)) continue;
      if (Horizontal(locked.joints, f, ankle, f - 1) <= 0.02) continue;
      ++fast;
      const double lifted = locked.joints[(f * kNumJoints + ankle) * 3 + 1] -
                            rigid.joints[(f * kNumJoints + ankle) * 3 + 1];
      EXPECT_GT(lifted, 0.01) << "frame " << f << " leg " << leg;
    }
  }
  EXPECT_GT(fast, 0);  // the steps happen
  EXPECT_GT(locked.foot_lock.stepped, 0);
}

TEST(MotionCleanupTest, FootLockStepsOverATenthOfASecondAtLeast) {
  // The planted foot skates at 1.2 m/s, as the demo model's do: the foot steps after it again and
  // again, lifted. Each step takes kMinStepSeconds at least (the lift lasts 5 frames or more).
  // Before, a step closed its 0.15 m in 4-5 frames here (lifted in 4), the lift rising 30 mm in
  // the first: on the model's bent legs the shin and thigh snapped round by more than 15 degrees
  // a frame.
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 6 * kStepFrames;
  const std::vector<float> joints = Walk(skeleton, kFrames, 0.02);
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  EXPECT_GT(locked.foot_lock.stepped, 2);
  const int64_t shortest_step = std::llround(kMinStepSeconds * kFps) - 1;  // lifted frames
  int64_t steps = 0;
  for (int leg = 0; leg < 2; ++leg) {
    const int ankle = kLeftAnkle + leg;
    int64_t lifted_run = 0;
    for (int64_t f = 0; f < kFrames; ++f) {
      const double lift = locked.joints[(f * kNumJoints + ankle) * 3 + 1] -
                          rigid.joints[(f * kNumJoints + ankle) * 3 + 1];
      const bool in_contact = locked.foot_contacts[f * 4 + leg] != 0;
      if (lift > 0.002 && in_contact) {
        ++lifted_run;
        continue;
      }
      if (lifted_run > 0) {
        ++steps;
        EXPECT_GE(lifted_run, shortest_step) << "a step ending at frame " << f << " leg " << leg;
      }
      lifted_run = 0;
    }
  }
  EXPECT_GT(steps, 2);
}

// `joints` (frames, 24, 3) played at `speed(t)` walk frames per frame (linear between frames, so
// the bones stretch a little; RIGID makes them rigid again), up to the walk's last frame.
template <typename Speed>
std::vector<float> Retimed(const std::vector<float>& joints, int64_t frames, Speed speed) {
  std::vector<float> out;
  for (double t = 0; t <= frames - 1; t += speed(t)) {
    const int64_t f = std::min<int64_t>(static_cast<int64_t>(t), frames - 2);
    const double w = t - f;
    for (int64_t i = 0; i < kPoseChannels; ++i) {
      out.push_back(static_cast<float>((1 - w) * joints[f * kPoseChannels + i] +
                                       w * joints[(f + 1) * kPoseChannels + i]));
    }
  }
  return out;
}

TEST(MotionCleanupTest, FootLockCatchesUpSlowlyWhereTheDanceSlowsDown) {
  // The walk slows to a fifth of its speed over walk frames 44-60 (a motion beat, as the Beat
  // Align Score finds them). In it the left foot starts its swing low over the floor, its pin
  // holding it back (~80 mm by lift-off), and then catches up in the air. The catch-up slows with
  // the dance (the pace, kMinCatchUpPace): no frame of the slow passage moves the shown ankle by
  // more than 30 mm, and the foot has caught up before the passage ends. Before, the catch-up
  // closed the gap at kMinCatchUpSpeed whatever the dance did (the ankle moving 49 mm in a frame),
  // and the fast foot filled the beat in.
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kWalkFrames = 4 * kStepFrames;
  constexpr double kSlowFrom = 44, kSlowTo = 60, kSlowSpeed = 0.2;  // walk frames, speed
  const std::vector<float> joints =
      Retimed(Walk(skeleton, kWalkFrames, 0.003), kWalkFrames,
              [&](double t) { return t >= kSlowFrom && t < kSlowTo ? kSlowSpeed : 1.0; });
  const int64_t frames = static_cast<int64_t>(joints.size()) / kPoseChannels;
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, frames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, frames);
  // The passage's frames of the retimed walk.
  const auto slow_first = static_cast<int64_t>(kSlowFrom);
  const auto slow_last = slow_first + static_cast<int64_t>((kSlowTo - kSlowFrom) / kSlowSpeed) - 1;
  double fastest = 0, largest_offset = 0;
  for (int64_t f = slow_first + 1; f <= slow_last; ++f) {
    fastest = std::max(fastest, Horizontal(locked.joints, f, kLeftAnkle, f - 1));
    largest_offset = std::max(largest_offset, Distance(locked.joints, rigid.joints, f, kLeftAnkle));
  }
  EXPECT_GT(largest_offset, 0.05);  // there is a gap to catch up
  EXPECT_LT(fastest, 0.03);
  EXPECT_LT(Distance(locked.joints, rigid.joints, slow_last, kLeftAnkle), 1e-3);
}

TEST(MotionCleanupTest, FootLockKeepsTheJumpOfASinkingDance) {
  // A dancer standing on the floor whose root sinks 1 mm a frame (as generated dances drift), and
  // who jumps 0.15 m at frame 120 (0.5 s in the air). The root is lifted so that no joint is under
  // the floor, and the lift falls back no faster than kLiftFallSpeed: the feet still leave the
  // floor by most of the jump. Before, the lift followed the lowest joint frame by frame, and the
  // jump of a sunk dance was pressed flat onto the floor (its feet rose 15 mm, not 0.15 m).
  const RestSkeleton skeleton = WalkSkeleton();
  constexpr int64_t kFrames = 200, kJumpStart = 120, kJumpFrames = 30;
  constexpr double kJumpHeight = 0.15, kSink = 0.001;
  const std::vector<float> stand = Walk(skeleton, 1);
  std::vector<float> joints(kFrames * kPoseChannels);
  for (int64_t f = 0; f < kFrames; ++f) {
    const int64_t t = f - kJumpStart;
    const double jump =
        t >= 0 && t < kJumpFrames ? kJumpHeight * std::sin(M_PI * t / kJumpFrames) : 0;
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) {
        joints[(f * kNumJoints + j) * 3 + c] =
            stand[j * 3 + c] + static_cast<float>(c == 1 ? jump - kSink * f : 0);
      }
    }
  }
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  const double floor = -FloorHeight(skeleton);
  double lowest = 0, peak = -1;
  for (int64_t f = 0; f < kFrames; ++f) {
    double frame_lowest = 1e9;
    for (int j = 0; j < kNumJoints; ++j) {
      frame_lowest = std::min<double>(frame_lowest, locked.joints[(f * kNumJoints + j) * 3 + 1]);
    }
    lowest = std::min(lowest, frame_lowest - floor);
    if (f >= kJumpStart && f < kJumpStart + kJumpFrames)
      peak = std::max(peak, frame_lowest - floor);
  }
  EXPECT_GT(lowest, -1e-4);             // nothing under the floor
  EXPECT_GT(peak, 0.75 * kJumpHeight);  // the feet leave it by most of the jump
  EXPECT_GT(locked.foot_lock.lifted_frames, 100);
}

// The shortest distance (metres) between the left and the right leg's shins (knee -> ankle) and
// feet (ankle -> toe) in frame f, from 21 points along each segment (a few millimetres over).
double LegGap(const std::vector<float>& joints, int64_t f) {
  auto at = [&](int j) {
    return Eigen::Vector3d(joints[(f * kNumJoints + j) * 3], joints[(f * kNumJoints + j) * 3 + 1],
                           joints[(f * kNumJoints + j) * 3 + 2]);
  };
  const std::pair<int, int> left[] = {{kLeftKnee, kLeftAnkle}, {kLeftAnkle, kLeftFoot}};
  const std::pair<int, int> right[] = {{kRightKnee, kRightAnkle}, {kRightAnkle, kRightFoot}};
  double gap = 1e9;
  for (const auto& [a0, a1] : left) {
    for (const auto& [b0, b1] : right) {
      for (int i = 0; i <= 20; ++i) {
        for (int k = 0; k <= 20; ++k) {
          const Eigen::Vector3d p = at(a0) + (at(a1) - at(a0)) * (i / 20.0);
          const Eigen::Vector3d q = at(b0) + (at(b1) - at(b0)) * (k / 20.0);
          gap = std::min(gap, (p - q).norm());
        }
      }
    }
  }
  return gap;
}

TEST(MotionCleanupTest, FootLockKeepsTheLegsApart) {
  // The dancer stands; then, over one second, the planted left foot slides 0.11 m outwards (+x)
  // on the floor while the right foot, raised 8 cm (out of contact), crosses over to x = +0.07,
  // where the left foot stood. Generated, the legs stay at least 10 cm apart. The pin holds the
  // left foot near where it stood (the slide is about kPinSlack), so the right leg would come
  // through it; the pin lets go and the foot steps out of the way: the legs are closer than
  // kMinLegGap for about as long as the step takes (kMinStepSeconds). Before, they were for 98
  // frames (1.6 s).
  const RestSkeleton skeleton = WalkSkeleton();
  const std::array<Eigen::Vector3d, kNumJoints> rest = skeleton.RestPositions();
  constexpr int64_t kFrames = 150, kMoveStart = 30, kMoveFrames = 60;
  constexpr double kSlide = 0.11, kRaise = 0.08, kCrossTo = 0.07;
  std::vector<float> joints(kFrames * kPoseChannels);
  for (int64_t f = 0; f < kFrames; ++f) {
    const double s = std::clamp(static_cast<double>(f - kMoveStart) / kMoveFrames, 0.0, 1.0);
    std::array<Eigen::Vector3d, kNumJoints> p;
    for (int j = 0; j < kNumJoints; ++j) p[j] = rest[j] + Eigen::Vector3d(0, -kPelvisDrop, 0);
    Eigen::Vector3d left = rest[kLeftAnkle], right = rest[kRightAnkle];
    left[0] += kSlide * s;
    right[0] += (kCrossTo - right[0]) * s;
    right[1] += kRaise * std::min(1.0, 4 * s);
    for (const auto& [hip, knee, ankle, toe, position] :
         {std::tuple{kLeftHip, kLeftKnee, kLeftAnkle, kLeftFoot, left},
          std::tuple{kRightHip, kRightKnee, kRightAnkle, kRightFoot, right}}) {
      p[knee] = Knee(p[hip], position, skeleton.BoneLength(knee), skeleton.BoneLength(ankle));
      p[ankle] = position;
      p[toe] = position + rest[toe] - rest[ankle];
    }
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c)
        joints[(f * kNumJoints + j) * 3 + c] = static_cast<float>(p[j][c]);
    }
  }
  const CleanedMotion rigid = Clean(skeleton, MotionCleanup::kRigid, joints, kFrames);
  const CleanedMotion locked = Clean(skeleton, MotionCleanup::kFootLock, joints, kFrames);
  int64_t close = 0;
  for (int64_t f = 0; f < kFrames; ++f) {
    ASSERT_GE(LegGap(rigid.joints, f), kMinLegGap) << "frame " << f;  // the generated legs
    close += LegGap(locked.joints, f) < kMinLegGap ? 1 : 0;
  }
  EXPECT_LE(close, std::llround(kMinStepSeconds * kFps) + 2);
  EXPECT_GT(locked.foot_lock.kept_apart, 0);
  // The pin held the left foot until then: it did not just follow the generated foot.
  EXPECT_LT(Horizontal(locked.joints, kMoveStart + kMoveFrames / 4, kLeftAnkle, kMoveStart), 0.005);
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
