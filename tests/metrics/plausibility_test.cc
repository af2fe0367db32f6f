// The plausibility measures: each against the reference code's numbers on the clips of
// tests/data/metrics (Lodge's calc_foot_skating_ratio, EDGE's calc_physical_score; penetration
// and bone variation against a numpy implementation; plausibility_expected.json, made by
// tools/reference_data/make_plausibility_reference.py), and each on constructed motion whose
// answer is known (thresholds, Lodge's quirks, the rotation turn of a known bend).
#include "core/metrics/plausibility.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/common/constants.h"
#include "core/common/smpl_skeleton.h"
#include "core/metrics/motion_evaluation.h"
#include "core/motion/kinematics.h"
#include "core/motion/rest_skeleton.h"
#include "nlohmann/json.hpp"
#include "tests/metrics/metrics_reference.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {
namespace {

constexpr char kExpected[] = "metrics/plausibility_expected.json";

absl::StatusOr<std::vector<float>> ReadClip(const std::string& name, int64_t* frames) {
  absl::StatusOr<NpyArray> a = testing::ReadTestNpy("metrics/clips/" + name + ".npy");
  if (!a.ok()) return a.status();
  *frames = a->shape[0];
  return a->ToFloat();
}

// Expects `value` to be null exactly when `expected` is, and within kReferenceTolerance.
void ExpectOptional(const std::optional<double>& value, const nlohmann::json& expected,
                    Agreement* agreement, const std::string& what) {
  ASSERT_EQ(value.has_value(), !expected.is_null()) << what;
  if (!value.has_value()) return;
  EXPECT_LE(agreement->Add(*value, expected.get<double>()), kReferenceTolerance)
      << what << ": " << *value << " vs " << expected;
}

TEST(PlausibilityReference, EveryClipAgreesWithLodgeEdgeAndNumpy) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json expected, testing::ReadTestJson(kExpected));
  ASSERT_GE(expected.at("clips").size(), 8u);
  Agreement skating("foot_skating_ratio (Lodge, per foot)"), pfc("pfc (EDGE)"),
      penetration("ground_penetration_mm (numpy)"), bones("bone_length_cv (numpy)");
  for (const auto& [name, e] : expected.at("clips").items()) {
    SCOPED_TRACE(name);
    int64_t frames = 0;
    ASSERT_OK_AND_ASSIGN(const std::vector<float> joints, ReadClip(name, &frames));
    ASSERT_EQ(frames, e.at("frames").get<int64_t>());
    const Plausibility p = MeasurePlausibility(joints, frames);
    EXPECT_EQ(p.floor_height, e.at("floor_height").get<double>());  // float32 either way
    ExpectOptional(p.skating.left, e.at("lodge_left_ratio"), &skating, "left");
    ExpectOptional(p.skating.right, e.at("lodge_right_ratio"), &skating, "right");
    ExpectOptional(p.pfc, e.contains("edge_pfc") ? e.at("edge_pfc") : nlohmann::json(), &pfc,
                   "pfc");
    EXPECT_LE(penetration.Add(p.penetration.max_mm, e.at("ground_penetration_mm").get<double>()),
              kReferenceTolerance);
    EXPECT_LE(bones.Add(p.bones.mean_cv, e.at("bone_length_cv").get<double>()),
              kReferenceTolerance);
    EXPECT_LE(bones.Add(p.bones.max_cv, e.at("bone_length_cv_max").get<double>()),
              kReferenceTolerance);
  }
}

TEST(PlausibilityReference, SetFiguresAgreeWithLodgesMainAndEdgesFolderMean) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json expected, testing::ReadTestJson(kExpected));
  const nlohmann::json& cli = expected.at("cli");
  std::vector<MotionClip> generated, reference;
  for (const auto& name : cli.at("clips")) {
    ASSERT_OK_AND_ASSIGN(
        MotionClip c,
        ReadMotionClip(testing::TestDataPath("metrics/clips/" + name.get<std::string>() + ".npy")));
    generated.push_back(std::move(c));
  }
  for (const char* name : {"ref_400_a", "ref_400_b"}) {
    ASSERT_OK_AND_ASSIGN(
        MotionClip c,
        ReadMotionClip(testing::TestDataPath(std::string("metrics/clips/") + name + ".npy")));
    reference.push_back(std::move(c));
  }
  ASSERT_OK_AND_ASSIGN(const MotionEvaluation e, EvaluateMotion(generated, reference));
  const PlausibilitySummary& p = e.generated.plausibility;
  Agreement set("foot_skating_ratio and pfc of a set");
  ASSERT_TRUE(p.foot_skating_ratio.has_value());
  EXPECT_LE(set.Add(*p.foot_skating_ratio, cli.at("lodge_foot_skating_ratio").get<double>()),
            kReferenceTolerance);
  ASSERT_TRUE(p.pfc.has_value());
  EXPECT_LE(set.Add(*p.pfc, cli.at("edge_pfc").get<double>()), kReferenceTolerance);
}

// ------------------------------------------------------------------------------------------
// Constructed motion.

// `frames` frames of the rest T-pose with the toes on y = 0 (so Lodge's floor is 0), and the
// ankles kAnkleHeight above it (in contact by Lodge's thresholds).
constexpr float kAnkleHeight = 0.06f;
std::vector<float> StandingFrames(int64_t frames) {
  std::array<double, kNumJoints> lengths{};
  for (int j = 1; j < kNumJoints; ++j) {
    const std::array<double, 3> o = SmplRestOffset(j);
    lengths[j] = std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
  }
  const auto rest = motion::MakeRestSkeleton(lengths).RestPositions();
  std::vector<float> joints(frames * kPoseChannels);
  for (int64_t f = 0; f < frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) {
        const double lift = c == 1 ? -rest[kLeftFoot][1] : 0.0;
        joints[(f * kNumJoints + j) * 3 + c] = static_cast<float>(rest[j][c] + lift);
      }
    }
    for (const int ankle : {kLeftAnkle, kRightAnkle}) {
      joints[(f * kNumJoints + ankle) * 3 + 1] = kAnkleHeight;
    }
  }
  return joints;
}

// Moves joint j of every 60 fps frame f by f * step along `axis`.
void Drift(std::vector<float>* joints, int joint, int axis, double step_per_frame) {
  const int64_t frames = static_cast<int64_t>(joints->size()) / kPoseChannels;
  for (int64_t f = 0; f < frames; ++f) {
    (*joints)[(f * kNumJoints + joint) * 3 + axis] += static_cast<float>(f * step_per_frame);
  }
}

std::vector<float> Floor(int64_t frames, float height) {
  return std::vector<float>(frames, height);
}

TEST(FootSkating, CountsContactFramesThatSlideAsLodgeDoes) {
  constexpr int64_t kFrames = 61;  // 31 frames at 30 fps
  std::vector<float> joints = StandingFrames(kFrames);
  ASSERT_EQ(LodgeFloorHeight(joints), 0.0);
  FootSkating s = FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.0f));
  EXPECT_EQ(s.left_contacts, 31);
  EXPECT_EQ(s.right_contacts, 31);
  EXPECT_EQ(s.ratio, 0.0);

  // The left toe slides 0.024 m in x a 30 fps frame: |mean(dx, dz)| = 0.012 > 0.01. Every contact
  // frame but the last (whose velocity Lodge sets to 0) slides.
  Drift(&joints, kLeftFoot, 0, 0.012);
  s = FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.0f));
  EXPECT_EQ(s.left_slides, 30);
  EXPECT_DOUBLE_EQ(*s.left, 30.0 / 31.0);
  EXPECT_EQ(*s.right, 0.0);
  EXPECT_DOUBLE_EQ(*s.ratio, 15.0 / 31.0);

  // 0.018 m a 30 fps frame is a mean of 0.009: no slide (Lodge's threshold is on the mean of the
  // components, so a horizontal speed of 0.54 m/s along x goes unnoticed).
  joints = StandingFrames(kFrames);
  Drift(&joints, kLeftAnkle, 0, 0.009);
  EXPECT_EQ(FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.0f)).left_slides, 0);
  // Lodge's quirk: equal and opposite x and z steps average to 0, whatever their size.
  joints = StandingFrames(kFrames);
  Drift(&joints, kRightAnkle, 0, 0.05);
  Drift(&joints, kRightAnkle, 2, -0.05);
  EXPECT_EQ(FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.0f)).right_slides, 0);

  // A foot lifted above the contact heights has no contact frame: its ratio is undefined and the
  // clip's ratio is the other foot's.
  joints = StandingFrames(kFrames);
  Drift(&joints, kRightAnkle, 2, 0.02);  // slides
  for (int64_t f = 0; f < kFrames; ++f) joints[(f * kNumJoints + kLeftAnkle) * 3 + 1] = 0.081f;
  s = FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.0f));
  EXPECT_FALSE(s.left.has_value());
  EXPECT_DOUBLE_EQ(*s.ratio, 30.0 / 31.0);
  // The floor raised by 0.03 m puts the lifted ankle back in contact.
  EXPECT_EQ(FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.03f)).left_contacts, 31);
}

TEST(FootSkating, ATrackingFloorFollowsADriftingDancer) {
  // The whole dancer rises 0.9 cm/s (the demo model's order) for 10 s; the left toe slides.
  constexpr int64_t kFrames = 601;  // 301 frames at 30 fps
  constexpr double kRise = 0.009 / kDanceFps;
  std::vector<float> joints = StandingFrames(kFrames);
  for (int j = 0; j < kNumJoints; ++j) Drift(&joints, j, 1, kRise);
  Drift(&joints, kLeftFoot, 0, 0.012);
  // Lodge's floor stays at frame 0's toes: the ankles (0.06 m up at frame 0) leave its 0.08 m
  // band after 2.2 s, 60 fps frame 133: contacts at 30 fps frames 0..66 only.
  const FootSkating fixed = FootSkatingRatio(joints, kFrames, Floor(kFrames, 0.0f));
  EXPECT_EQ(fixed.right_contacts, 67);
  EXPECT_EQ(fixed.left_slides, 67);
  // The tracking floor (1 s either side) lags the toes by at most 30 frames of rise (0.27 cm):
  // every frame is a contact, every one but the last slides on the left.
  const std::vector<float> floor = TrackingFloor(joints, kFrames, 30);
  EXPECT_EQ(floor[0], 0.0f);
  EXPECT_NEAR(floor[300], 270 * kRise, 1e-6);  // frame 270's toe
  EXPECT_NEAR(floor[600], 570 * kRise, 1e-6);
  const FootSkating tracked = FootSkatingRatio(joints, kFrames, floor);
  EXPECT_EQ(tracked.right_contacts, 301);
  EXPECT_EQ(tracked.left_slides, 300);
  EXPECT_EQ(*tracked.right, 0.0);
  // MeasurePlausibility with a 2 s window: the same floor.
  PlausibilityOptions options;
  options.floor_window_seconds = 2.0;
  EXPECT_EQ(MeasurePlausibility(joints, kFrames, options).skating.left_slides, 300);
}

TEST(FootSkating, LodgesFloorIsTheFirstFramesToes) {
  std::vector<float> joints = StandingFrames(3);
  joints[kLeftFoot * 3 + 1] = 0.015f;  // within 0.02 of the right toe (0): their mean
  EXPECT_EQ(LodgeFloorHeight(joints), 0.0075f);
  joints[kLeftFoot * 3 + 1] = 0.025f;  // further apart: the lower one
  EXPECT_EQ(LodgeFloorHeight(joints), 0.0f);
}

// The root's height at 60 fps frame f: rising with +2 m/s^2 until 30 fps frame 15, then
// accelerating downwards at 4 m/s^2 (continuous speed).
double RootLift(int64_t f) {
  constexpr double kUp = 2.0, kDown = -4.0, kTurn = 15.0 / 30.0;
  const double t = f / kDanceFps;
  if (t <= kTurn) return 0.5 * kUp * t * t;
  const double u = t - kTurn;
  return 0.5 * kUp * kTurn * kTurn + kUp * kTurn * u + 0.5 * kDown * u * u;
}

TEST(PhysicalFootContact, IsTheFeetsSlowerStepsTimesTheRootsUpwardAcceleration) {
  constexpr int64_t kFrames = 61;  // 31 frames at 30 fps: 29 accelerations, centred on 1..29
  std::vector<float> joints = StandingFrames(kFrames);
  // No root acceleration: EDGE's 0 / 0, taken as 0.
  EXPECT_EQ(PhysicalFootContactLoss(joints, kFrames), 0.0);
  for (int64_t f = 0; f < kFrames; ++f) {
    joints[(f * kNumJoints + kPelvis) * 3 + 1] += static_cast<float>(RootLift(f));
  }
  // Feet still: no loss whatever the root does.
  EXPECT_EQ(PhysicalFootContactLoss(joints, kFrames), 0.0);
  // The left foot's joints slide 0.01 m a 30 fps frame along x; on the right the toe 0.02 and
  // the ankle 0.03 along z: the slower joint of each foot counts, 0.01 x 0.02 = 2e-4. The root's
  // acceleration, normalised by its largest, is 1 at the 14 frames 1..14 and clamped to 0 from
  // frame 15 on (-1 m/s^2 at 15, -4 after: falling needs no push), so the loss is
  // 2e-4 x 14 / 29 (without the clamp it would be 2e-4 x (14 x 0.5 + 0.25 + 14) / 29).
  Drift(&joints, kLeftAnkle, 0, 0.005);
  Drift(&joints, kLeftFoot, 0, 0.005);
  Drift(&joints, kRightFoot, 2, 0.01);
  Drift(&joints, kRightAnkle, 2, 0.015);
  const double expected = 2e-4 * 14 / 29;
  const std::optional<double> loss = PhysicalFootContactLoss(joints, kFrames);
  ASSERT_TRUE(loss.has_value());
  // float32 positions: second differences of heights near 1 m carry ~1e-4 relative error.
  EXPECT_NEAR(*loss, expected, 1e-3 * expected);
  EXPECT_NEAR(*MeasurePlausibility(joints, kFrames).pfc, expected * kPfcScale, 1e-3);
  // Fewer than 3 frames at 30 fps: undefined.
  EXPECT_FALSE(PhysicalFootContactLoss(joints, 4).has_value());
  EXPECT_TRUE(PhysicalFootContactLoss(joints, 5).has_value());
}

TEST(GroundPenetration, IsTheDeepestJointUnderTheFloor) {
  constexpr int64_t kFrames = 20;
  std::vector<float> joints = StandingFrames(kFrames);
  GroundPenetration g = MeasureGroundPenetration(joints, kFrames, 0.0);
  EXPECT_EQ(g.max_mm, 0.0);
  EXPECT_EQ(g.frames_beyond, 0);
  joints[(7 * kNumJoints + kRightFoot) * 3 + 1] = -0.012f;
  joints[(9 * kNumJoints + kLeftWrist) * 3 + 1] = -0.003f;  // within the 5 mm tolerance
  g = MeasureGroundPenetration(joints, kFrames, 0.0);
  EXPECT_NEAR(g.max_mm, 12.0, 1e-4);
  EXPECT_EQ(g.frame, 7);
  EXPECT_EQ(g.joint, kRightFoot);
  EXPECT_EQ(g.frames_beyond, 1);
  // A floor 0.1 m lower: nothing sinks.
  EXPECT_EQ(MeasureGroundPenetration(joints, kFrames, -0.1).max_mm, 0.0);
}

TEST(BoneLengthVariation, IsTheCoefficientOfVariationOfEachBone) {
  constexpr int64_t kFrames = 40;
  std::vector<float> joints = StandingFrames(kFrames);
  BoneLengthVariation b = MeasureBoneLengthVariation(joints, kFrames);
  // The ankles were moved off the rest pose, but every frame is the same: rigid.
  EXPECT_LT(b.max_cv, 1e-12);
  // The left forearm 10 % longer and shorter in turn (the wrist and hand move along it, so the
  // hand's bone stays rigid): CV 0.1 for that bone, 0.1 / 23 on average.
  for (int64_t f = 0; f < kFrames; ++f) {
    const double scale = f % 2 == 0 ? 1.1 : 0.9;
    float* elbow = &joints[(f * kNumJoints + kLeftElbow) * 3];
    float* wrist = &joints[(f * kNumJoints + kLeftWrist) * 3];
    float* hand = &joints[(f * kNumJoints + kLeftHand) * 3];
    for (int c = 0; c < 3; ++c) {
      const float shift = static_cast<float>((scale - 1) * (wrist[c] - elbow[c]));
      wrist[c] += shift;
      hand[c] += shift;
    }
  }
  b = MeasureBoneLengthVariation(joints, kFrames);
  EXPECT_NEAR(b.max_cv, 0.1, 1e-6);
  EXPECT_EQ(b.max_bone, kLeftWrist);
  EXPECT_NEAR(b.mean_cv, 0.1 / 23, 1e-7);
}

TEST(RotationTurn, FindsTheJointAndFrameOfAKnownTurn) {
  std::array<double, kNumJoints> lengths{};
  for (int j = 1; j < kNumJoints; ++j) {
    const std::array<double, 3> o = SmplRestOffset(j);
    lengths[j] = std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
  }
  const motion::RestSkeleton skeleton = motion::MakeRestSkeleton(lengths);
  // The left knee bends about +x (the shin goes back): 30 degrees, 75 from frame 10 on, and back
  // by 1 degree a frame from frame 20.
  constexpr int64_t kFrames = 40;
  motion::MotionFrames m;
  m.num_frames = kFrames;
  m.local_rotations.assign(kFrames * kNumJoints * 4, 0.0f);
  m.root_positions.assign(kFrames * 3, 0.0f);
  for (int64_t f = 0; f < kFrames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) m.local_rotations[(f * kNumJoints + j) * 4 + 3] = 1.0f;
    double degrees = f < 10 ? 30 : 75;
    if (f >= 20) degrees = 75 - (f - 19);
    const double half = DegToRad(degrees) / 2;
    m.local_rotations[(f * kNumJoints + kLeftKnee) * 4 + 0] = static_cast<float>(std::sin(half));
    m.local_rotations[(f * kNumJoints + kLeftKnee) * 4 + 3] = static_cast<float>(std::cos(half));
  }
  const std::vector<float> joints = motion::ForwardKinematics(skeleton, m);
  ASSERT_OK_AND_ASSIGN(const RotationTurn turn, MeasureRotationTurn(joints, kFrames));
  EXPECT_NEAR(turn.max_degrees, 45.0, 0.01);
  EXPECT_EQ(turn.joint, kLeftKnee);
  EXPECT_EQ(turn.frame, 10);
  EXPECT_EQ(turn.pops, 1);
  // The same on the skeleton given (what evaluate-motion --model does).
  ASSERT_OK_AND_ASSIGN(const RotationTurn given, MeasureRotationTurn(joints, kFrames, &skeleton));
  EXPECT_NEAR(given.max_degrees, 45.0, 0.01);
  EXPECT_EQ(given.joint, kLeftKnee);
  EXPECT_EQ(given.frame, 10);
  // All joints on one point: the inverse kinematics refuses the clip, and the clip's other
  // measures are still made.
  const std::vector<float> point(3 * kPoseChannels, 0.5f);
  EXPECT_FALSE(MeasureRotationTurn(point, 3).ok());
  const Plausibility p = MeasurePlausibility(point, 3);
  EXPECT_FALSE(p.turn.has_value());
  EXPECT_FALSE(p.turn_error.empty());
}

}  // namespace
}  // namespace bailando::metrics
